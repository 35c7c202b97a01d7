"""Closed-loop rollout of a cycle: the operator at ``control_dt``, the plant at ``sim_dt``.

One jitted ``lax.scan`` over control intervals, each an inner scan of substeps; pure in every
argument, so ``jax.vmap`` over machine params gives a batch of machines in one compiled run.
"""

from functools import partial
from types import ModuleType

import jax
from jax import Array

from controllers import operator
from excavator_env.energy import ledger_add, ledger_init
from excavator_env.integrate import hold_substeps
from excavator_env.params.types import MachineParams


@partial(jax.jit, static_argnames=("circuit", "control_dt", "n_sub"))
def simulate_cycle(
    circuit: ModuleType,
    machine: MachineParams,
    operator_params: operator.OperatorParams,
    x_ref: Array,
    v_ref: Array,
    theta0: Array,
    speed: Array,
    control_dt: float,
    n_sub: int,
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """Track the references ``x_ref``, ``v_ref`` (n_steps, 3) from rest at ``theta0``.

    Returns the final plant state, the cycle's ledger [J] and a timeseries dict whose entries
    have a leading ``n_steps`` axis (``ledger_step`` holds each interval's energies [J]).
    """
    sim_dt = control_dt / n_sub
    state0 = circuit.initial_state(machine, theta0)

    def interval(carry, ref):
        plant, op_state, led = carry
        x_target, v_target = ref
        stroke = circuit.outputs(machine, plant)["x"]
        spool, op_state = operator.update(
            operator_params, op_state, stroke, x_target, v_target, control_dt
        )
        command = circuit.Command(spool=spool, speed=speed)
        plant, energies, _ = hold_substeps(circuit.step, machine, plant, command, sim_dt, n_sub)
        record = {**circuit.outputs(machine, plant), "spool_cmd": spool, "ledger_step": energies}
        return (plant, op_state, ledger_add(led, energies)), record

    carry0 = (state0, operator.init(operator_params), ledger_init())
    (final, _, led), series = jax.lax.scan(interval, carry0, (x_ref, v_ref))
    return final, led.total, series
