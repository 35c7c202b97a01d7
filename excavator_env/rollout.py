"""Closed-loop rollout of a cycle: the operator at ``control_dt``, the plant at ``sim_dt``.

One jitted ``lax.scan`` over control intervals, each an inner scan of substeps; pure in every
argument, so ``jax.vmap`` over machine params gives a batch of machines in one compiled run.
"""

from collections.abc import Callable
from functools import partial
from types import ModuleType

import equinox as eqx
import jax
from jax import Array
from jax import numpy as jnp

from controllers import operator
from excavator_env.energy import ledger_add, ledger_init
from excavator_env.integrate import hold_substeps, reference_interval
from excavator_env.params.types import MachineParams


def _rollout(
    circuit: ModuleType,
    machine: MachineParams,
    operator_params: operator.OperatorParams,
    x_ref: Array,
    v_ref: Array,
    theta0: Array,
    speed: Array,
    control_dt: float,
    advance: Callable,
    pump_law: ModuleType | None = None,
    pump_params: object = None,
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """The closed loop; ``advance(plant, command)`` integrates one control interval.

    ``pump_law`` (an ``init``/``update`` module, e.g. :mod:`controllers.pump_margin`) sets the
    displacement command from measured pressures where the circuit takes one.
    """
    state0 = circuit.initial_state(machine, theta0)

    def interval(carry, ref):
        plant, op_state, pump_state, led = carry
        x_target, v_target = ref
        measured = circuit.outputs(machine, plant)
        spool, op_state = operator.update(
            operator_params, op_state, measured["x"], x_target, v_target, control_dt
        )
        if pump_law is None:
            command = circuit.Command(spool=spool, speed=speed)
        else:
            displacement, pump_state = pump_law.update(
                pump_params, pump_state, measured["p_pump"], measured["p_ls"], control_dt
            )
            command = circuit.Command(spool=spool, speed=speed, displacement=displacement)
        plant, energies = advance(plant, command)
        record = {**circuit.outputs(machine, plant), "spool_cmd": spool, "ledger_step": energies}
        return (plant, op_state, pump_state, ledger_add(led, energies)), record

    pump_state0 = None if pump_law is None else pump_law.init(pump_params)
    carry0 = (state0, operator.init(operator_params), pump_state0, ledger_init())
    (final, _, _, led), series = jax.lax.scan(interval, carry0, (x_ref, v_ref))
    return final, led.total, series


@partial(jax.jit, static_argnames=("circuit", "control_dt", "n_sub", "pump_law"))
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
    pump_law: ModuleType | None = None,
    pump_params: object = None,
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """Track the references ``x_ref``, ``v_ref`` (n_steps, 3) from rest at ``theta0``.

    Returns the final plant state, the cycle's ledger [J] and a timeseries dict whose entries
    have a leading ``n_steps`` axis (``ledger_step`` holds each interval's energies [J]).
    """
    sim_dt = control_dt / n_sub

    def advance(plant, command):
        plant, energies, _ = hold_substeps(circuit.step, machine, plant, command, sim_dt, n_sub)
        return plant, energies

    return _rollout(
        circuit, machine, operator_params, x_ref, v_ref, theta0, speed, control_dt, advance,
        pump_law, pump_params,
    )  # fmt: skip


@partial(jax.jit, static_argnames=("circuit", "control_dt"))
def reference_cycle(
    circuit: ModuleType,
    machine: MachineParams,
    operator_params: operator.OperatorParams,
    x_ref: Array,
    v_ref: Array,
    theta0: Array,
    speed: Array,
    control_dt: float,
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """:func:`simulate_cycle` with every control interval solved adaptively (DESIGN.md 3).

    The operator is sampled at the same instants and its command held over each interval, as
    in the environment. Call it under ``jax.enable_x64(True)`` with float64 inputs
    (:func:`as_float64`) for the float64 reference.
    """

    def advance(plant, command):
        return reference_interval(circuit, machine, plant, command, control_dt)

    return _rollout(
        circuit, machine, operator_params, x_ref, v_ref, theta0, speed, control_dt, advance
    )


def as_float64(tree: object) -> object:
    """Every floating-point leaf of a pytree cast to float64 (under ``jax.enable_x64``)."""

    def cast(leaf):
        if isinstance(leaf, float) or jnp.issubdtype(jnp.result_type(leaf), jnp.floating):
            return jnp.asarray(leaf, jnp.float64)
        return leaf

    return jax.tree.map(cast, tree)


@partial(jax.jit, static_argnames=("circuit", "sim_dt", "n_sub"))
def simulate_open_loop(
    circuit: ModuleType,
    machine: MachineParams,
    state0: object,
    commands: object,
    sim_dt: float,
    n_sub: int,
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """Hold each command of ``commands`` (a ``circuit.Command`` with a leading ``n_steps`` axis)
    for ``n_sub`` plant steps of ``sim_dt`` from ``state0``.

    Returns the final state, the ledger [J] and a timeseries of the outputs with the plant state
    under ``"state"``, every entry with a leading ``n_steps`` axis.
    """

    def interval(carry, command):
        plant, led = carry
        plant, energies, _ = hold_substeps(circuit.step, machine, plant, command, sim_dt, n_sub)
        record = {**circuit.outputs(machine, plant), "state": plant}
        return (plant, ledger_add(led, energies)), record

    (final, led), series = jax.lax.scan(interval, (state0, ledger_init()), commands)
    return final, led.total, series


def simulate_bench_cycle(
    circuit: ModuleType, rig: object, cycle: object, n_sub: int, displacement: float = 1.0
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """Run a rig cycle (:class:`excavator_env.cycles.bench.BenchCycle`) open loop: the rig's
    regulator set to the cycle's margin, its pump at the cycle's speed, a constant EH
    displacement command; returns what :func:`simulate_open_loop` returns."""
    params = eqx.tree_at(lambda p: p.ls.regulator.margin, rig, cycle.margin)
    state0 = eqx.tree_at(lambda s: s.speed, circuit.initial_state(params), jnp.asarray(cycle.speed))
    commands = circuit.Command(
        spool=jnp.asarray(cycle.spool),
        speed=jnp.full(cycle.n_steps, cycle.speed),
        displacement=jnp.full(cycle.n_steps, displacement),
        load_pressure=jnp.asarray(cycle.load_pressure),
    )
    return simulate_open_loop(circuit, params, state0, commands, cycle.control_dt / n_sub, n_sub)
