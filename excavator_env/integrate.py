"""Fixed-step integration with substeps, and the adaptive stiff reference solve.

The integrator knows no hydraulics: a circuit module provides ``step(params, state, command,
dt)`` and ``rhs(params, state, command)``; the controller provides ``command_fn``.
"""

import math
from collections.abc import Callable
from typing import Any

import jax
from jax import Array

from excavator_env.energy import Ledger, ledger_add, ledger_init, with_residual

SUBSTEP_RTOL = 1e-9  # relative tolerance on control_dt / sim_dt being an integer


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
    step_fn: Callable, params: Any, state: Any, command: Any, sim_dt: float, n: int
) -> tuple[Any, dict[str, Array], Ledger]:
    """Run ``n`` plant steps with the command held; return state, summed energies, ledger."""

    def body(carry: tuple[Any, Ledger], _: None) -> tuple[tuple[Any, Ledger], None]:
        st, led = carry
        st, energies = step_fn(params, st, command, sim_dt)
        return (st, ledger_add(led, with_residual(energies))), None

    (state, interval), _ = jax.lax.scan(body, (state, ledger_init()), None, length=n)
    return state, interval.total, interval
