"""Fixed-step integration with substeps, and the adaptive stiff reference solve.

The integrator knows no hydraulics: a circuit module provides ``step(params, state, command,
dt)`` and ``rhs(params, state, command)``; the controller provides ``command_fn``.
"""

import math
from typing import Any

import diffrax
import jax
from jax import Array
from jax import numpy as jnp

from excavator_env.energy import LOSS_KEYS, with_residual

SUBSTEP_RTOL = 1e-9  # relative tolerance on control_dt / sim_dt being an integer
# [-] reference solve: relative error per step. Against 1e-7 on jcb_micro open-centre digging
# (150 intervals) every ledger category moved by at most 0.03 J of 5,701 J input (DESIGN.md 3's
# bound is at least 0.57 J there), in 2.8 x fewer steps
REFERENCE_RTOL = 1e-5
REFERENCE_ATOL = 1e-9  # [state units] absolute floor; bristle states are ~1e-4 m
REFERENCE_MAX_STEPS = 100_000  # per control interval; an end-stop impact needs a few thousand


def n_substeps(control_dt: float, sim_dt: float) -> int:
    """Substeps per control interval; a clear error unless ``control_dt / sim_dt`` is an integer."""
    if not (control_dt > 0 and sim_dt > 0 and math.isfinite(control_dt / sim_dt)):
        raise ValueError(
            f"integrator: control_dt ({control_dt}) and sim_dt ({sim_dt}) must be positive"
        )
    ratio = control_dt / sim_dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > SUBSTEP_RTOL * ratio:
        raise ValueError(
            f"integrator.sim_dt: {sim_dt} s must divide control_dt = {control_dt} s into an "
            f"integer number of substeps (got {ratio:.6g})"
        )
    return n


def hold_substeps(
    circuit: Any, params: Any, state: Any, command: Any, sim_dt: float, n: int
) -> tuple[Any, dict[str, Array]]:
    """Run ``n`` plant steps of ``circuit.step`` with the command held; the new state and the
    interval's energies [J] with every ledger key.

    The steps' flow energies are summed (ten float32 terms: no compensation needed; the episode
    ledgers compensate). The entries that are changes of a state function
    (``circuit.state_energies``: stored oil energy, the front's mechanical energy) telescope over
    the interval, so they are taken once, from its end states, instead of every step.
    """

    def body(carry: tuple[Any, dict[str, Array]], _: None):
        st, total = carry
        st, energies = step_fn(params, st, command, sim_dt)
        return (st, {k: total[k] + energies[k] for k in total}), None

    step_fn = circuit.step
    zero = jnp.zeros((), jnp.result_type(float))
    probe = jax.eval_shape(lambda: step_fn(params, state, command, sim_dt)[1])
    (end, total), _ = jax.lax.scan(body, (state, dict.fromkeys(probe, zero)), None, length=n)
    before, after = circuit.state_energies(params, state), circuit.state_energies(params, end)
    total.update({key: after[key] - before[key] for key in after})
    return end, with_residual(total)


def reference_interval(
    circuit: Any,
    params: Any,
    state: Any,
    command: Any,
    control_dt: float,
    rtol: float = REFERENCE_RTOL,
) -> tuple[Any, dict[str, Array]]:
    """Integrate ``circuit.rhs`` over one control interval with the command held, adaptively.

    An L-stable implicit Runge-Kutta method (Kvaerno5, diffrax) with error control on the state
    and on the integrated loss powers, relative tolerance ``rtol`` per step; run it in float64
    (``jax.enable_x64``). Returns the state
    at the end of the interval and the interval's energies [J] with every ledger key.
    """
    power_keys = ("input", *LOSS_KEYS)

    def vector_field(t: Array, y: tuple, args: None) -> tuple:
        derivative, powers = circuit.rhs(params, y[0], command)
        zero = jnp.zeros_like(powers["input"])
        rates = {key: powers.get(key, zero) for key in power_keys}
        return derivative, rates, powers["tip_power"]

    zero = jnp.zeros((), jnp.result_type(float))
    y0 = (state, dict.fromkeys(power_keys, zero), zero)
    solution = diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field),
        diffrax.Kvaerno5(),
        t0=0.0,
        t1=control_dt,
        dt0=None,
        y0=y0,
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=REFERENCE_ATOL),
        saveat=diffrax.SaveAt(t1=True),
        max_steps=REFERENCE_MAX_STEPS,
    )
    new_state, losses, tip_work = jax.tree.map(lambda leaf: leaf[-1], solution.ys)
    energies = dict(losses)
    mechanical = circuit.mechanical_energy(params, new_state) - circuit.mechanical_energy(
        params, state
    )
    energies["actuator_work"] = mechanical - tip_work
    energies["fluid_stored"] = circuit.stored_energy(params, new_state) - circuit.stored_energy(
        params, state
    )
    return new_state, with_residual(energies)
