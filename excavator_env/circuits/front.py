"""The excavator front every circuit drives: cylinders, their chambers, the linkage.

Circuit-independent pieces of the plant step: geometry, chamber capacitances with the work-line
hoses lumped in, the mechanical update (LuGre bristles by their exact exponential update,
friction and end-stop damping implicit in the 3x3 velocity solve, positions after velocities),
and the state functions the ledger uses (mechanical and elastic energy).
"""

from typing import NamedTuple

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import MachineParams
from excavator_env.plant import cylinder, linkage
from excavator_env.plant.fluid import capacitance, compression_energy
from excavator_env.plant.hose import hose_capacitance


def geometry(params: MachineParams, theta: Array) -> tuple[Array, Array]:
    """Strokes [m] and stroke rates per joint rate [m/rad], shape (3,) each."""
    return linkage.strokes_and_jacobian(params.linkage, theta)


def mechanical_energy(params: MachineParams, theta: Array, omega: Array) -> Array:
    """[J] potential plus kinetic energy of the front."""
    lk = params.linkage
    return linkage.potential_energy(lk, theta) + linkage.kinetic_energy(lk, theta, omega)


def work_potential(params: MachineParams, theta: Array, omega: Array) -> Array:
    """[J] potential plus kinetic energy minus the constant tip force's potential ``F . r_tip``:
    its change over any interval is the actuators' net work on the front (``actuator_work``)."""
    lk = params.linkage
    tip_potential = jnp.sum(lk.tip_force * linkage.tip_position(lk, theta))
    return mechanical_energy(params, theta, omega) - tip_potential


def tip_power(params: MachineParams, theta: Array, omega: Array) -> Array:
    """[W] power of the constant tip force on the moving tip, ``F . v_tip``."""
    lk = params.linkage
    return jnp.sum(lk.tip_force * linkage.tip_velocity(lk, theta, omega))


def chamber_capacitances(params: MachineParams, x: Array) -> tuple[Array, Array]:
    """[m^3/Pa] of both chambers of each cylinder, their work-line hoses lumped in (DESIGN.md 3:
    a hose node of its own would have a ~0.06 ms time constant)."""
    fl, lines = params.fluid, params.lines
    v_a, v_b = cylinder.chamber_volumes(params.cylinders, x, params.linkage.cylinder_stroke)
    c_a = capacitance(fl, v_a) + hose_capacitance(fl, lines.work_lines_a)
    c_b = capacitance(fl, v_b) + hose_capacitance(fl, lines.work_lines_b)
    return c_a, c_b


def chamber_energy(params: MachineParams, theta: Array, p_a: Array, p_b: Array) -> Array:
    """[J] elastic energy of oil and hose walls in every chamber."""
    c_a, c_b = chamber_capacitances(params, linkage.strokes(params.linkage, theta))
    fl = params.fluid
    return jnp.sum(compression_energy(fl, c_a, p_a) + compression_energy(fl, c_b, p_b))


def holding_pressures(params: MachineParams, theta: Array) -> tuple[Array, Array]:
    """[Pa] chamber pressures that hold the front still at ``theta``: the loaded side balances
    gravity exactly, the other sits at tank pressure."""
    fl, cyl = params.fluid, params.cylinders
    _, jac = geometry(params, theta)
    force = -linkage.gravity_forces(params.linkage, theta) / jac  # [N] rod force that holds it
    return (
        fl.p_tank + jnp.maximum(force, 0.0) / cyl.area_a,
        fl.p_tank + jnp.maximum(-force, 0.0) / cyl.area_b,
    )


def generalised_forces(
    params: MachineParams, theta: Array, omega: Array, rod_force: Array, jac: Array
) -> Array:
    """[N m] gravity, velocity terms, cylinder and external forces on the joints."""
    lk = params.linkage
    return (
        linkage.gravity_forces(lk, theta)
        - linkage.velocity_forces(lk, theta, omega)
        + jac * rod_force
        + linkage.tip_force_generalised(lk, theta)
    )


def solve_3x3(a: Array, b: Array) -> Array:
    """``a^-1 b`` for one 3x3 system by its adjugate (Cramer's rule).

    The front's mass matrices are symmetric positive definite and well conditioned; the closed
    form is exact to rounding and, batched, about a quarter of the plant step's cost cheaper than
    an LU factorisation (benchmarks/plant_speed.py).
    """
    c0, c1, c2 = jnp.cross(a[1], a[2]), jnp.cross(a[2], a[0]), jnp.cross(a[0], a[1])
    return (c0 * b[0] + c1 * b[1] + c2 * b[2]) / jnp.sum(a[0] * c0)


class FrontStep(NamedTuple):
    theta: Array  # [rad]
    omega: Array  # [rad/s]
    z: Array  # [m] bristle deflections
    actuators: Array  # [J] friction, end stops and leakage over the step


def advance(
    params: MachineParams,
    theta: Array,
    omega: Array,
    z: Array,
    p_a: Array,
    p_b: Array,
    dt: float,
    x: Array,
    jac: Array,
) -> FrontStep:
    """Move the front over ``dt`` under the new chamber pressures (symplectic Euler); ``x`` and
    ``jac`` are :func:`geometry` at ``theta``, which the circuit step has already computed."""
    fl, cyl, lk = params.fluid, params.cylinders, params.linkage
    v = jac * omega
    stroke = lk.cylinder_stroke
    fr = cyl.friction
    z_new = cylinder.lugre_z_update(fr, z, v, dt)
    z_dot = (z_new - z) / dt
    damping = fr.sigma1 + fr.sigma2 + cylinder.end_stop_damping(cyl, x, v, stroke)
    f_friction_explicit = fr.sigma0 * z_new + fr.sigma1 * (z_dot - v)
    f_spring = cylinder.end_stop_force(cyl, x, jnp.zeros_like(v), stroke)
    rod_force_explicit = cylinder.piston_force(cyl, fl, p_a, p_b) - f_friction_explicit - f_spring
    gen = generalised_forces(params, theta, omega, rod_force_explicit, jac)
    mass = linkage.mass_matrix(lk, theta)
    momentum = jnp.sum(mass * omega, axis=1)  # M omega, fused (a 3x3 dot is a kernel call)
    omega_new = solve_3x3(mass + dt * jnp.diag(jac * jac * damping), momentum + dt * gen)
    theta_new = theta + dt * omega_new
    v_new = jac * omega_new
    friction_power = (f_friction_explicit + f_spring + damping * v_new) * v_new
    _, _, leak_loss = cylinder.leakage(cyl, fl, p_a, p_b)
    return FrontStep(
        theta_new, omega_new, z_new, (jnp.sum(friction_power) + jnp.sum(leak_loss)) * dt
    )


def rates(
    params: MachineParams, theta: Array, omega: Array, z: Array, p_a: Array, p_b: Array
) -> tuple[Array, Array, Array]:
    """Continuous-time ``d omega/dt``, ``dz/dt`` and the actuator loss power [W]."""
    fl, cyl, lk = params.fluid, params.cylinders, params.linkage
    x, jac = geometry(params, theta)
    v = jac * omega
    fr = cyl.friction
    z_dot = v - cylinder.lugre_rate(fr, v) * z
    f_friction = cylinder.lugre_force(fr, z, z_dot, v)
    f_end = cylinder.end_stop_force(cyl, x, v, lk.cylinder_stroke)
    rod_force = cylinder.piston_force(cyl, fl, p_a, p_b) - f_friction - f_end
    gen = generalised_forces(params, theta, omega, rod_force, jac)
    d_omega = solve_3x3(linkage.mass_matrix(lk, theta), gen)
    _, _, leak_loss = cylinder.leakage(cyl, fl, p_a, p_b)
    return d_omega, z_dot, jnp.sum((f_friction + f_end) * v + leak_loss)
