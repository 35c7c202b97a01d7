"""JCB micro excavator of the EL-Zon project, electric drive, fixed pumps, PVG 32 open centre.

Reference:
    "Efficiency Study of an Electro-Hydraulic Excavator" (seed 004, ``../shared/seeds/004_*``):
    pumps, valve data (Table 2), LuGre friction (Table 3), masses (Table 4), PRV settings.
    Geometry: the eXact electric arm (github xuexianlim/eXactMPC, ``excavatorConstants.m``),
    the public template of this machine class (physics.md section 3.1).

Tags in the comments: ``[S:004 T2]`` seed and table; ``[V]`` public source; ``[estimate]`` with
the reason for the value; ``[calibrated]`` fitted by ``experiments/calibrate_jcb_micro.py`` to
seed 004 Table 5 on ``jcmas_digging`` (never on ``jcmas_levelling``).
"""

import equinox as eqx
import numpy as np
from jax import numpy as jnp

from excavator_env.params.sets import bench_two_sections
from excavator_env.params.sets.parts import P_ATM, exact_geometry, hoses, vg46_oil
from excavator_env.params.sets.pump_losses import AXIAL_PISTON, EXTERNAL_GEAR, mcandlish_dorey
from excavator_env.params.types import (
    CylinderParams,
    DriveParams,
    DutyCycleParams,
    FlowSharingParams,
    KarnoppParams,
    LineParams,
    LinkageParams,
    LsHardware,
    LuGreParams,
    MachineParams,
    MakeupParams,
    OrificeParams,
    PavParams,
    ReliefParams,
    SpoolValveParams,
)
from excavator_env.plant.orifice import kv_from_nominal

LPM = 1.0 / 60000.0  # [m^3/s] per l/min, used only to state catalogue values
MPA = 1.0e6  # [Pa]
RPM = 2.0 * np.pi / 60.0  # [rad/s] per r/min

# Calibrated vector (experiments/calibrate_jcb_micro.py, target seed 004 Table 5, digging cycle)
CALIBRATED = {
    "pump.drag_share": 0.371297,  # [-]
    "drive.speed_nominal": 111.851,  # [rad/s] (1068 r/min)
    "fluid.temperature": 294.852,  # [K]
}


def _ls_hardware(spools: SpoolValveParams) -> LsHardware:
    """LS and EH circuits sized for this machine [estimate]: a 12 cm^3/rev swash-plate pump that
    matches the gear pumps' flow at the same drive speed, scaled from the MVP60-84 grey box of
    ``bench_two_sections`` (torques with displacement, lengths with its cube root), and
    flow-sharing sections with the PVG spools' metering (seed 004 Table 2)."""
    big = bench_two_sections.parameters().ls
    r = 12.0 / 84.0  # [-] displacement ratio
    length = r ** (1.0 / 3.0)
    radius = big.pump.pitch_radius * length
    pump = eqx.tree_at(
        lambda p: (
            p.hydraulics, p.inertia, p.friction, p.piston_area, p.pitch_radius,
            p.pivot_offset, p.spring_torque_full, p.spring_torque_zero, p.actuator_area,
            p.actuator_arm, p.control_kv,
        ),
        big.pump,
        (
            # the gear pumps' 2 x 6 cm^3/rev [S:004 T1], on the axial piston pumps' loss basis
            mcandlish_dorey(12.0e-6, AXIAL_PISTON),
            big.pump.inertia * r ** (5.0 / 3.0),  # mass ~ L^3, radius of gyration ~ L
            KarnoppParams(
                viscous=big.pump.friction.viscous * r, coulomb=big.pump.friction.coulomb * r,
                static=big.pump.friction.static * r, stribeck=big.pump.friction.stribeck,
                stick_rate=big.pump.friction.stick_rate,
            ),
            float(12.0e-6 / (9.0 * 2.0 * radius * np.tan(big.pump.alpha_max))),
            radius,
            0.9 * 2.0 * radius / np.pi,
            big.pump.spring_torque_full * r,
            big.pump.spring_torque_zero * r,
            big.pump.actuator_area * length**2,
            big.pump.actuator_arm * length,
            big.pump.control_kv * r,
        ),
    )  # fmt: skip
    cutoff = 17.0 * MPA  # [Pa] below the 18 MPa valve-block PRV [S:004 2.3]
    return LsHardware(
        pump=pump,
        regulator=eqx.tree_at(lambda g: g.cutoff, big.regulator, cutoff),  # 2 MPa margin
        eh=eqx.tree_at(lambda e: e.cutoff, big.eh, cutoff),
        sections=FlowSharingParams(
            kv_meter=spools.kv_pa,  # the PVG spools' metering [S:004 T2]
            kv_out=spools.kv_at,
            kv_compensator=jnp.full(3, kv_from_nominal(8.0 * LPM, 0.3 * MPA)),
            preload=jnp.full(3, 0.02 * MPA),  # [Pa] [estimate] as the rig's sections
            gradient=jnp.full(3, 0.02 * MPA),
            deadband=spools.deadband,
            leak_conductance=spools.leak_conductance,
            time_constant=spools.time_constant,
            rate=spools.rate,
            ls_bleed=0.2 * LPM / (10.0 * MPA),  # [m^3/(s Pa)] [estimate] 0.2 l/min at 10 MPa
        ),
        relief=ReliefParams(
            p_crack=jnp.array([18.0 * MPA + P_ATM]),  # [Pa] the valve-block PRV [S:004 2.3]
            conductance=jnp.array([24.0 * LPM / (1.0 * MPA)]),
            smoothing=0.1 * MPA,
        ),
    )


def parameters(calibrated: dict[str, float] | None = None) -> MachineParams:
    """Parameter set of the JCB micro excavator; ``calibrated`` overrides the fitted vector."""
    cal = {**CALIBRATED, **(calibrated or {})}

    fluid = vg46_oil(cal["fluid.temperature"])  # [K] [calibrated] seed 004 gives no oil temperature

    # Work-line hoses [estimate]: 1/4 in bore (the smallest hydraulic hose, what a sub-1 t front
    # carries; total hose mass 1.7 kg in seed 004 Table 4); lengths routed from the valve along
    # the front to the boom, arm and bucket cylinders (a declared choice: docs/calibration.md)
    work_d = [6.35e-3] * 3  # [m]
    work_len = [1.5, 2.5, 3.2]  # [m]
    work_zeta = [2.0, 2.5, 3.0]  # [-] fittings and bends [K: 0.2-1.5 each, physics.md 6.1]
    lines = LineParams(
        pump_line=hoses([9.5e-3], [1.0], [2.0]),  # [estimate] 3/8 in pump hose
        work_lines_a=hoses(work_d, work_len, work_zeta),
        work_lines_b=hoses(work_d, work_len, work_zeta),
        return_line=hoses([12.7e-3], [1.5], [2.0]),  # [estimate] 1/2 in return
        # [estimate] return filter: 0.3 bar at 24 l/min, a clean 10 um return filter element
        filter_resistance=0.3e5 / (24.0 * LPM),  # [Pa s/m^3]
        # [estimate] pump outlet, junction block and PVP gallery, 0.05 l (the pump hose apart)
        pump_gallery_volume=0.05e-3,  # [m^3]
    )

    bore = np.array([0.050, 0.045, 0.040])  # [m] [estimate: <1 t micro class, below 1-2 t 50-70 mm]
    rod = np.array([0.030, 0.025, 0.025])  # [m] [estimate: same]
    end_clearance = 0.015  # [m] [estimate] dead length at each end (cushion, ports)
    area_a = np.pi / 4 * bore**2
    area_b = np.pi / 4 * (bore**2 - rod**2)
    cylinders = CylinderParams(
        bore=jnp.array(bore),
        rod=jnp.array(rod),
        dead_volume_a=jnp.array(area_a * end_clearance),  # [m^3] hoses are added by the circuit
        dead_volume_b=jnp.array(area_b * end_clearance),  # [m^3]
        # [estimate] piston seal ~0.1 cm^3/min at 10 MPa (elastomer seals, near leak-free)
        leak_internal=jnp.full(3, 0.1e-6 / 60.0 / 10.0e6),  # [m^3/(s Pa)]
        # [estimate] rod seal weeps ~0.01 cm^3/min at 10 MPa
        leak_external=jnp.full(3, 0.01e-6 / 60.0 / 10.0e6),  # [m^3/(s Pa)]
        # [estimate] end stops: steel contact through a cushion, stiff yet stable at 2 ms steps
        end_stiffness=jnp.full(3, 2.0e7),  # [N/m]
        end_damping=jnp.full(3, 2.0e5),  # [N s/m]
        # [estimate] no end cushions: cylinders of this size usually have none
        cushion_length=jnp.full(3, 0.02),  # [m]
        cushion_damping=jnp.zeros(3),  # [N s/m]
        friction=LuGreParams(  # [S:004 T3]
            v_stribeck=jnp.array([0.001, 0.001, 0.001]),  # [m/s]
            f_coulomb=jnp.array([200.0, 200.0, 200.0]),  # [N]
            f_static=jnp.array([800.0, 400.0, 400.0]),  # [N]
            sigma0=jnp.array([1.6e6, 1.6e6, 1.6e6]),  # [N/m]
            sigma1=jnp.array([5.0e3, 5.0e3, 5.0e3]),  # [N s/m]
            sigma2=jnp.array([5.0e3, 5.0e3, 2.0e3]),  # [N s/m]
        ),
    )

    # Masses [S:004 T4] lumped per body [estimate of the split]: boom with both cylinders mounted
    # on it, hoses and pins 1-4, 6; arm with the bucket cylinder, linkages and pins 5, 7-11.
    pins_boom = 4 * 1.08 + 0.63  # [kg]
    pins_arm = 2 * 0.66 + 2 * 0.83 + 2 * 0.74  # [kg]
    mass = np.array(
        [59.50 + 16.67 + 11.57 + 1.70 + pins_boom, 28.00 + 9.41 + 10.00 + pins_arm, 30.00]
    )
    # [estimate] inertias about the centres of mass: eXact values scaled by the mass ratio
    inertia = np.array([67.77, 30.26, 3.02]) * mass / np.array([227.3, 130.1, 53.0])
    linkage = LinkageParams(
        **exact_geometry(1.0),  # pins [V: eXactMPC, physics.md 3.1]
        mass=jnp.array(mass),
        inertia=jnp.array(inertia),
        gravity=9.81,  # [m/s^2]
        payload_mass=0.0,  # [kg] free-space cycles of seed 004
        tip_force=jnp.zeros(2),  # [N] no soil contact in seed 004
    )

    spools = SpoolValveParams(  # PVB 157B6100, spool 7005
        kv_pa=kv_from_nominal(jnp.array([5.6, 5.3, 5.4]) * LPM, 1.0 * MPA),  # [S:004 T2]
        kv_at=kv_from_nominal(jnp.array([6.1, 6.2, 6.1]) * LPM, 1.0 * MPA),  # [S:004 T2]
        deadband=jnp.full(3, 0.12),  # [-] [estimate] PVG 32 spool overlap ~0.8 of 7 mm travel
        # [-] [estimate] tank edges open ahead of the inlet edges by half of the 0.10 that still
        # seals a centred spool (a sensitivity of under 0.05 tolerance per 10 % of that range on
        # every Table 5 share: docs/calibration.md)
        meter_out_lead=jnp.full(3, 0.05),
        # [estimate] neutral leakage A/B->T ~20 cm^3/min at 10 MPa (PVG 32 class catalogue figure)
        leak_conductance=jnp.full(3, 20.0e-6 / 60.0 / 10.0e6),  # [m^3/(s Pa)]
        # [estimate] PVED-CC: ~0.1-0.15 s neutral-to-full; Bak & Hansen's lag is only indicative
        time_constant=jnp.full(3, 0.03),  # [s]
        rate=jnp.full(3, 8.0),  # [1/s]
        ls_smoothing=0.05,  # [-] [estimate] LS port opens just after the metering overlap
    )

    pav = PavParams(
        # [Pa] [estimate, a declared choice] the smallest margin at which the smallest spool
        # (5.3 l/min at 1 MPa, seed 004 Table 2) passes the cycles' 5.5 l/min per section fully
        # open: the cycle-timing rule and this margin are one choice (docs/calibration.md)
        margin=1.08 * MPA,  # (5.5 / 5.3)^2 = 1.077 MPa, rounded up
        gradient=0.5 * MPA,  # [Pa] [estimate] spring gradient: +0.5 MPa from crack to full open
        # [estimate] full opening passes the seed's 140 l/min saturation at 1 MPa
        flow_coefficient=float(kv_from_nominal(140.0 * LPM, 1.0 * MPA)),
        flow_max=140.0 * LPM,  # [m^3/s] [S:004 2.3]
        time_constant=0.005,  # [s] [estimate] small spool, pilot-free
        rate=20.0,  # [1/s] [estimate] full stroke in 50 ms; seed 004 adds a rate limiter
    )
    relief = ReliefParams(
        # [S:004 2.3] junction-block PRV (measured limit 12-13 MPa) and valve-block PRV 18 MPa
        p_crack=jnp.array([12.0 * MPA + P_ATM, 18.0 * MPA + P_ATM]),  # [Pa] absolute
        conductance=jnp.full(2, 24.0 * LPM / (1.0 * MPA)),  # [estimate] full pump flow at +1 MPa
        smoothing=0.1 * MPA,  # [Pa] [estimate] cracking corner of a direct-acting PRV
    )
    makeup = MakeupParams(
        p_crack=0.02 * MPA,  # [Pa] [estimate] soft check-valve spring
        # [estimate] sized for the suction flow of a falling front: 60 l/min at 0.05 MPa
        conductance=60.0 * LPM / (0.05 * MPA),  # [m^3/(s Pa)]
        smoothing=5.0e3,  # [Pa] [estimate]
    )
    # 2 x 6 cm^3/rev Parker PGP511 [S:004 T1] on the gear pumps' catalogue basis, with the share
    # of its loss that is standby drag [calibrated] (pump_losses: one basis for every pump)
    pump = mcandlish_dorey(12.0e-6, EXTERNAL_GEAR._replace(drag_share=cal["pump.drag_share"]))
    drive = DriveParams(
        # [calibrated] seed 004 gives no speed, only that it is constant
        speed_nominal=cal["drive.speed_nominal"],  # [rad/s]
        speed_min=1000.0 * RPM,  # [rad/s] [estimate] lower end for a commanded speed
        speed_max=3000.0 * RPM,  # [rad/s] [estimate] 10 kW motor; PGP511 allows more
        speed_rate=2000.0 * RPM,  # [rad/s^2] [estimate] ramp of a PMSM drive on a battery
        speed_time_constant=0.05,  # [s] [estimate] closed speed loop of a 10 kW drive
    )
    return MachineParams(
        ls=_ls_hardware(spools),
        fluid=fluid,
        orifice=OrificeParams(p_transition=0.05 * MPA),  # [Pa] [estimate] seed gives none
        linkage=linkage,
        cylinders=cylinders,
        pump=pump,
        drive=drive,
        pav=pav,
        relief=relief,
        spools=spools,
        makeup=makeup,
        lines=lines,
        # [estimate, docs/cycles.md] 10 l/min peak demand, 80 % of 12.6 l/min (the pumps' flow at
        # the 12 MPa relief at the calibrated speed); 5.5 l/min per section, what the smallest
        # Table 2 spool (5.3 l/min at 1 MPa) passes at the PAV margin
        duty=DutyCycleParams(
            length_scale=1.0,  # [-] seed 004's own scaling
            supply_flow=10.0 * LPM,
            section_flow=5.5 * LPM,
            ramp=0.2,  # [s]
            min_duration=1.0,  # [s]
            settle=0.3,  # [s]
        ),
    )
