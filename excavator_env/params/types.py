"""Typed, frozen parameter pytrees of every plant component.

Every field is SI and carries its unit in a comment; the values (and their sources) live in the
named parameter sets under :mod:`excavator_env.params.sets`. Per-actuator fields are arrays of
shape ``(3,)`` ordered ``(boom, arm, bucket)``. All leaves are data, so ``jax.vmap`` over a batch
of parameter sets is domain randomisation or a sweep.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array

ACTUATORS = ("boom", "arm", "bucket")


class FluidParams(eqx.Module):
    """Mineral hydraulic oil of one ISO VG grade, held at a constant temperature in a run.

    Density and viscosity at the temperature come from :mod:`excavator_env.plant.fluid`.
    """

    temperature: float  # [K] bulk oil temperature
    nu_40: float  # [m^2/s] kinematic viscosity at 40 C (the ISO VG grade)
    nu_100: float  # [m^2/s] kinematic viscosity at 100 C
    density_15: float  # [kg/m^3] density at 15 C
    expansion: float  # [1/K] volumetric thermal expansion coefficient
    bulk_modulus: float  # [Pa] oil's bulk modulus in rigid containers (hoses add their walls)
    p_tank: float  # [Pa] absolute tank (atmospheric) pressure; gauge pressures are relative to it
    p_vapour: float  # [Pa] absolute vapour pressure, the floor no chamber may go below


class OrificeParams(eqx.Module):
    """Shared constants of the two-regime orifice law (seed 004 eq. 1)."""

    p_transition: float  # [Pa] laminar/turbulent transition pressure drop


class HoseParams(eqx.Module):
    """A hose as resistive friction plus local losses; its volume is lumped into its chamber.

    Fields of shape ``(n,)`` describe ``n`` hoses at once.
    """

    diameter: Array  # [m] inner diameter
    length: Array  # [m]
    roughness: Array  # [-] relative roughness eps/d
    zeta: Array  # [-] sum of local loss coefficients (bends, fittings)
    wall_modulus: Array  # [Pa] the wall's share of compliance: 1/beta = 1/beta_oil + 1/wall

    @property
    def volume(self) -> Array:
        """[m^3] line volume."""
        return jnp.pi / 4.0 * self.diameter**2 * self.length


class LuGreParams(eqx.Module):
    """LuGre seal friction per cylinder (seed 004 eqs. 3-5, Table 3), shape (3,)."""

    v_stribeck: Array  # [m/s]
    f_coulomb: Array  # [N]
    f_static: Array  # [N]
    sigma0: Array  # [N/m] bristle stiffness
    sigma1: Array  # [N s/m] bristle damping
    sigma2: Array  # [N s/m] viscous coefficient


class CylinderParams(eqx.Module):
    """Double-acting cylinders, shape (3,). Chamber A is the cap side; extension is positive."""

    bore: Array  # [m] piston diameter
    rod: Array  # [m] rod diameter
    dead_volume_a: Array  # [m^3] cap-side dead volume in the cylinder (ports, cushion)
    dead_volume_b: Array  # [m^3] rod-side dead volume in the cylinder
    leak_internal: Array  # [m^3/(s Pa)] laminar piston-seal conductance A <-> B
    leak_external: Array  # [m^3/(s Pa)] laminar rod-seal conductance B -> ambient
    end_stiffness: Array  # [N/m] end-stop contact stiffness
    end_damping: Array  # [N s/m] end-stop contact damping
    cushion_length: Array  # [m] travel over which an end cushion closes, at either end
    cushion_damping: Array  # [N s/m] damping of a fully closed cushion (0: no cushions)
    friction: LuGreParams

    @property
    def area_a(self) -> Array:
        """[m^2] cap-side piston area."""
        return jnp.pi / 4.0 * self.bore**2

    @property
    def area_b(self) -> Array:
        """[m^2] rod-side annulus area."""
        return jnp.pi / 4.0 * (self.bore**2 - self.rod**2)


class LinkageParams(eqx.Module):
    """Planar boom-arm-bucket front on a fixed kingpost.

    Frames: base frame at the boom foot pin B, x forward, y up. The boom frame has x along B->A
    (arm pin), the arm frame x along A->L (bucket pin), the bucket frame x along L->M (tip).
    Joint angles are relative: ``theta = (boom vs base, arm vs boom, bucket vs arm)``.
    Points are 2-vectors in their body's frame.
    """

    boom_cyl_base: Array  # [m] C in base frame
    boom_cyl_rod: Array  # [m] D in boom frame
    arm_cyl_base: Array  # [m] E in boom frame
    boom_length: Array  # [m] |BA|
    arm_cyl_rod: Array  # [m] F in arm frame
    bucket_cyl_base: Array  # [m] G in arm frame
    link_pivot: Array  # [m] J in arm frame (arm-side link)
    arm_length: Array  # [m] |AL|
    bucket_link_pin: Array  # [m] K in bucket frame
    bucket_tip: Array  # [m] M in bucket frame
    link_arm_length: Array  # [m] |HJ|
    link_bucket_length: Array  # [m] |HK|
    cylinder_min_length: Array  # [m] pin-to-pin length fully retracted, shape (3,)
    cylinder_stroke: Array  # [m] stroke, shape (3,)
    mass: Array  # [kg] lumped body masses (boom, arm, bucket), shape (3,)
    com: Array  # [m] centres of mass in body frames, shape (3, 2)
    inertia: Array  # [kg m^2] moments of inertia about the centres of mass, shape (3,)
    ground_y: float  # [m] ground level in the base frame
    gravity: float  # [m/s^2]
    payload_mass: float  # [kg] optional payload at the bucket's centre of mass
    tip_force: Array  # [N] optional external force on the bucket tip (base frame), shape (2,)


class GearPumpParams(eqx.Module):
    """Fixed-displacement gear pump(s) on one shaft, McCandlish-Dorey loss model.

    Leakage ``q_L = C_s dp D / (2 pi mu)``, friction torque
    ``T_f = C_f dp D / (2 pi) + C_v mu omega D / (2 pi)`` (physics.md section 6.2).
    """

    displacement: float  # [m^3/rev] total displacement of all units on the shaft
    slip_coefficient: float  # [-] C_s
    friction_coefficient: float  # [-] C_f
    viscous_coefficient: float  # [-] C_v


class DriveParams(eqx.Module):
    """Electric drive, ideal (seed 004), with a commanded speed behind a rate limit."""

    speed_nominal: float  # [rad/s] constant speed of the baseline
    speed_min: float  # [rad/s] lower end of the commanded range
    speed_max: float  # [rad/s] upper end of the commanded range
    speed_rate: float  # [rad/s^2] ramp limit of the speed command
    speed_time_constant: float  # [s] lag of the speed loop below the ramp limit


class PavParams(eqx.Module):
    """Pressure adjustment spool of the open-centre PVP (the PAV).

    Target opening ``y* = clip((p_sys - p_LS - margin) / gradient, 0, 1)``; the spool follows with a
    first-order lag and a rate limit; flow is an orifice to the tank gallery, saturated.
    """

    margin: float  # [Pa] spring margin above the highest LS pressure
    gradient: float  # [Pa] pressure rise from cracking to full opening (spring gradient)
    flow_coefficient: float  # [m^3/(s sqrt(Pa))] K_v at full opening
    flow_max: float  # [m^3/s] saturation of the bypass flow
    time_constant: float  # [s]
    rate: float  # [1/s] rate limit on the normalised opening


class ReliefParams(eqx.Module):
    """Direct-acting relief valves from the pump gallery to tank, shape (n,)."""

    p_crack: Array  # [Pa] absolute cracking pressure
    conductance: Array  # [m^3/(s Pa)] flow gradient above cracking (override)
    smoothing: float  # [Pa] width of the smooth cracking corner


class SpoolValveParams(eqx.Module):
    """Basic modules (PVB) with four metering edges each, shape (3,) or (3, 2).

    Edge openings are linear in spool travel beyond the overlap (deadband); flow follows the
    orifice law with ``K_v`` from Table 2 of seed 004 plus a laminar clearance leakage.
    """

    kv_pa: Array  # [m^3/(s sqrt(Pa))] P->A and P->B at full opening
    kv_at: Array  # [m^3/(s sqrt(Pa))] A->T and B->T at full opening
    deadband: Array  # [-] normalised overlap of the meter-in edges P->A, P->B
    meter_out_lead: Array  # [-] travel by which the A/B->T edges open ahead of the meter-in edges
    leak_conductance: Array  # [m^3/(s Pa)] clearance leakage of a closed edge
    time_constant: Array  # [s] spool lag
    rate: Array  # [1/s] spool rate limit (normalised travel)
    ls_smoothing: float  # [-] width over which a spool's LS signal fades in past the overlap


class MakeupParams(eqx.Module):
    """Anti-cavitation (make-up) check valves from the tank gallery to every chamber."""

    p_crack: float  # [Pa] cracking pressure difference
    conductance: float  # [m^3/(s Pa)] flow gradient once open
    smoothing: float  # [Pa]


class LineParams(eqx.Module):
    """All hoses of the machine: pump line, six work lines, return line with filter."""

    pump_line: HoseParams  # shape (1,)
    work_lines_a: HoseParams  # shape (3,)
    work_lines_b: HoseParams  # shape (3,)
    return_line: HoseParams  # shape (1,)
    filter_resistance: float  # [Pa s/m^3] return filter, laminar
    pump_gallery_volume: float  # [m^3] pump outlet, junction block and valve inlet, pump hose aside


class DutyCycleParams(eqx.Module):
    """How the JCMAS cycles scale to a machine and how fast its operator moves.

    Waypoints are seed 004's micro-class ones (1.2 m loading height, 0.75 m digging depth, 1.7 m
    levelling) times ``length_scale``. Each segment lasts long enough that its peak total flow
    demand is ``supply_flow`` and no section's exceeds ``section_flow``; its acceleration and
    deceleration (``ramp`` each) blend into the neighbouring segments (docs/cycles.md).
    """

    length_scale: float  # [-] cycle dimensions relative to seed 004's scaled JCMAS cycles
    supply_flow: float  # [m^3/s] peak total demand of a segment
    section_flow: float  # [m^3/s] peak demand of any one section
    ramp: float  # [s] acceleration (and deceleration) time of a segment
    min_duration: float  # [s] shortest segment, at least two ramps
    settle: float  # [s] rest at the final pose, so the cycle ends still


class MachineParams(eqx.Module):
    """Everything a circuit needs: a machine's hardware as one pytree."""

    fluid: FluidParams
    orifice: OrificeParams
    linkage: LinkageParams
    cylinders: CylinderParams
    pump: GearPumpParams
    drive: DriveParams
    pav: PavParams
    relief: ReliefParams
    spools: SpoolValveParams
    makeup: MakeupParams
    lines: LineParams
    ls: LsHardware  # pump, regulators and flow-sharing sections of the LS and EH circuits
    duty: DutyCycleParams  # scaling and timing of the JCMAS cycles on this machine


class KarnoppParams(eqx.Module):
    """Swash-plate bearing friction, Karnopp stick-slip (seed 003 eq. 11, Table 1)."""

    viscous: float  # [N m s/rad] C
    coulomb: float  # [N m] T_c
    static: float  # [N m] T_Smax, break-away
    stribeck: float  # [s/rad] C_v, decay of the break-away excess with swash rate
    stick_rate: float  # [rad/s] |d alpha/dt| below which the plate may stick


class SwashPumpParams(eqx.Module):
    """Variable axial piston pump, grey box (seeds 000, 002, 003): swash plate and control piston.

    Losses of the rotating group follow ``GearPumpParams``' McCandlish-Dorey form on the full
    displacement (``hydraulics``), so standby losses stay at zero stroke.
    """

    hydraulics: GearPumpParams  # displacement = maximum displacement [m^3/rev], loss coefficients
    alpha_max: float  # [rad] swash angle at full displacement
    inertia: float  # [kg m^2] swash plate, slippers and hold-down, about the swash axis
    friction: KarnoppParams
    n_pistons: float  # [-]
    piston_area: float  # [m^2]
    pitch_radius: float  # [m] R, piston pitch circle radius
    pivot_offset: float  # [m] e, swash rotation axis offset (seed 003 eq. 1)
    swash_offset: float  # [m] a, geometric offset (seed 003 eq. 1)
    spring_torque_full: float  # [N m] return spring torque at full displacement (strokes)
    spring_torque_zero: float  # [N m] return spring torque at zero displacement
    actuator_area: float  # [m^2] control (destroke) piston
    actuator_arm: float  # [m] its lever about the swash axis
    control_kv: float  # [m^3/(s sqrt(Pa))] regulator edges at full opening (control flow)
    underlap: float  # [-] regulator spool underlap, normalised travel


class LsRegulatorParams(eqx.Module):
    """Hydromechanical regulator (seeds 000/002): flow compensator (margin) and pressure cut-off.

    Both spools are quasi-static: spool travel ``x = (p - set) / gradient``, their spring
    gradients, so the held margin droops with the control piston's position.
    """

    margin: float  # [Pa] FC set point, delivery minus LS pressure
    margin_gradient: float  # [Pa] FC spring gradient per unit normalised travel
    cutoff: float  # [Pa] PC set point (gauge)
    cutoff_gradient: float  # [Pa] PC spring gradient per unit normalised travel


class EhActuatorParams(eqx.Module):
    """Electro-hydraulic displacement control: a proportional valve on the control piston, closed
    on the measured swash angle, behind a commanded set point with bandwidth and rate limit."""

    time_constant: float  # [s] set-point filter, 1 / (2 pi bandwidth)
    rate: float  # [1/s] rate limit of the normalised displacement set point
    angle_band: float  # [rad] angle error that fully opens the proportional valve
    cutoff: float  # [Pa] hydraulic pressure cut-off kept as a safety (gauge)
    cutoff_gradient: float  # [Pa]


class FlowSharingParams(eqx.Module):
    """Post-compensated flow-sharing sections (Walvoil DPX type, seeds 000/001), shape (n,).

    Main-spool metering edge into an intermediate chamber, then a local compensator spool whose
    spring holds that chamber ``preload + gradient (1 - opening)`` above the LS pressure.
    """

    kv_meter: Array  # [m^3/(s sqrt(Pa))] P -> intermediate chamber at full spool opening
    kv_out: Array  # [m^3/(s sqrt(Pa))] A/B -> T at full spool opening
    kv_compensator: Array  # [m^3/(s sqrt(Pa))] compensator fully open
    preload: Array  # [Pa] compensator spring preload over its area
    gradient: Array  # [Pa] compensator spring gradient, fully open to closed
    deadband: Array  # [-] main-spool overlap
    leak_conductance: Array  # [m^3/(s Pa)] clearance leakage of a closed edge
    time_constant: Array  # [s] main-spool lag
    rate: Array  # [1/s] main-spool rate limit
    ls_bleed: float  # [m^3/(s Pa)] LS line bleed to tank (laminar)


class BenchLoadParams(eqx.Module):
    """Loads of a test rig: each section's port line ends in a proportional relief valve whose
    set pressure the rig commands (seed 001), shape (n,)."""

    volume: Array  # [m^3] port line and load-valve volume
    conductance: Array  # [m^3/(s Pa)] flow gradient of the load valve above its set pressure
    smoothing: float  # [Pa] cracking corner of the load valves


class LsHardware(eqx.Module):
    """What the load-sensing and electro-hydraulic circuits add to a machine: the swash-plate
    pump with both regulators, the flow-sharing sections and the main relief."""

    pump: SwashPumpParams
    regulator: LsRegulatorParams
    eh: EhActuatorParams
    sections: FlowSharingParams
    relief: ReliefParams  # main relief behind the pressure cut-off


class BenchParams(eqx.Module):
    """A pump and valve-block test rig without a front: LS or EH pump, sections, relief loads."""

    fluid: FluidParams
    orifice: OrificeParams
    ls: LsHardware
    drive: DriveParams
    loads: BenchLoadParams
    pump_line: HoseParams  # shape (1,)
    gallery_volume: float  # [m^3] pump outlet and valve inlet gallery, pump hose aside
