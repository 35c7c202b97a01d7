"""Closed-loop rollout of a cycle: the operator at ``control_dt``, the plant at ``sim_dt``.

One jitted ``lax.scan`` over control intervals, each an inner scan of substeps; pure in every
argument, so ``jax.vmap`` over machine params gives a batch of machines in one compiled run.
"""

from collections.abc import Callable
from functools import partial
from types import ModuleType
from typing import NamedTuple

import equinox as eqx
import jax
from jax import Array
from jax import numpy as jnp

from controllers import operator
from excavator_env.energy import ledger_add, ledger_init
from excavator_env.integrate import REFERENCE_RTOL, hold_substeps, reference_interval
from excavator_env.params.types import MachineParams


class _SpoolSource(NamedTuple):
    """Where a rollout's spool commands come from: ``update(state, strokes, ref)``."""

    state0: object
    update: Callable


def _operator_source(operator_params: operator.OperatorParams, control_dt: float) -> _SpoolSource:
    """The tracking operator: references ``(x_ref, v_ref)`` in, spool commands out."""

    def update(op_state, strokes, ref):
        x_target, v_target = ref
        return operator.update(operator_params, op_state, strokes, x_target, v_target, control_dt)

    return _SpoolSource(operator.init(operator_params), update)


def _playback_source() -> _SpoolSource:
    """An open-loop spool schedule: the reference is the command."""
    return _SpoolSource(None, lambda op_state, strokes, spool: (spool, op_state))


SETTLE_INTERVALS = 25  # [control intervals] 0.5 s with the spools centred: the pump side's
# slowest standby mode, the EH margin law's integral, settles in about 0.2 s


def with_front(standby: object, plant: object) -> object:
    """``standby``'s pump side (gallery, pump, regulator, spools, drive) with ``plant``'s front
    (pose, rates, chamber pressures and cavities, bristles)."""

    def front(s):
        return (s.theta, s.omega, s.p_a, s.p_b, s.z, s.cavity_a, s.cavity_b)

    return eqx.tree_at(front, standby, front(plant))


def _select(flag: Array, on_true: object, on_false: object) -> object:
    return jax.tree.map(lambda a, b: jnp.where(flag, a, b), on_true, on_false)


def _rollout(
    circuit: ModuleType,
    machine: MachineParams,
    source: _SpoolSource,
    refs: object,
    theta0: Array,
    speed: Array,
    control_dt: float,
    advance: Callable,
    pump_law: ModuleType | None = None,
    pump_params: object = None,
    settle_intervals: int = SETTLE_INTERVALS,
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """The loop over control intervals; ``advance(plant, command)`` integrates one of them.

    ``refs`` (leading axis ``n_steps``) feeds the spool ``source``; ``pump_law`` (an
    ``init``/``update`` module, e.g. :mod:`controllers.pump_margin`) sets the displacement
    command from measured pressures and this interval's spool commands where the circuit takes
    one. The cycle starts from the standby equilibrium: ``settle_intervals`` intervals first run
    with the spools centred, the drive at its nominal speed and the law in the loop, outside the
    ledger and the records, the front held at rest at ``theta0`` (its spools closed, it holds
    still). They share the cycle's compiled loop body. Every strategy, and the env's episodes
    (:func:`excavator_env.envs.core.standby_state`), start from that one standby: a speed
    strategy's ``speed`` takes over at the cycle's first interval, as a policy's would.
    """
    state0 = circuit.initial_state(machine, theta0)
    refs = jax.tree.map(
        lambda r: jnp.concatenate([jnp.zeros((settle_intervals, *r.shape[1:]), r.dtype), r]), refs
    )
    settling = jnp.arange(jax.tree.leaves(refs)[0].shape[0]) < settle_intervals

    def interval(carry, inputs):
        ref, standby = inputs
        plant, op_state, pump_state, led = carry
        measured = circuit.outputs(machine, plant)
        spool, op_next = source.update(op_state, measured["x"], ref)
        spool = jnp.where(standby, 0.0, spool)
        drive_speed = jnp.where(standby, machine.drive.speed_nominal, speed)
        if pump_law is None:
            command = circuit.Command(spool=spool, speed=drive_speed)
        else:
            displacement, pump_state = pump_law.update(
                pump_params, pump_state, measured["p_pump"], measured["p_ls"], spool, control_dt
            )
            command = circuit.Command(spool=spool, speed=drive_speed, displacement=displacement)
        moved, energies = advance(plant, command)
        plant = _select(standby, with_front(moved, state0), moved)
        op_state = _select(standby, op_state, op_next)
        led = _select(standby, led, ledger_add(led, energies))
        record = {**circuit.outputs(machine, plant), "spool_cmd": spool, "ledger_step": energies}
        return (plant, op_state, pump_state, led), record

    pump_state0 = None if pump_law is None else pump_law.init(pump_params)
    carry0 = (state0, source.state0, pump_state0, ledger_init())
    (final, _, _, led), series = jax.lax.scan(interval, carry0, (refs, settling))
    return final, led.total, jax.tree.map(lambda x: x[settle_intervals:], series)


def settle(
    circuit: ModuleType,
    machine: MachineParams,
    theta0: Array,
    control_dt: float,
    n_sub: int,
    pump_law: ModuleType | None = None,
    pump_params: object = None,
    intervals: int = SETTLE_INTERVALS,
) -> object:
    """The plant at its standby equilibrium at rest at joint angles ``theta0`` [rad] (3,), the
    drive at its nominal speed, as every cycle starts: :func:`_rollout` with no cycle after its
    ``intervals`` of settling."""
    speed = jnp.asarray(machine.drive.speed_nominal)
    final, _, _ = _rollout(
        circuit, machine, _playback_source(), jnp.zeros((0, 3)), theta0, speed, control_dt,
        _substeps(circuit, machine, control_dt, n_sub), pump_law, pump_params, intervals,
    )  # fmt: skip
    return final


def _substeps(circuit: ModuleType, machine: MachineParams, control_dt: float, n_sub: int):
    """``advance`` of :func:`_rollout` by ``n_sub`` fixed plant steps."""
    sim_dt = control_dt / n_sub

    def advance(plant, command):
        return hold_substeps(circuit, machine, plant, command, sim_dt, n_sub)

    return advance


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
    return _rollout(
        circuit, machine, _operator_source(operator_params, control_dt), (x_ref, v_ref), theta0,
        speed, control_dt, _substeps(circuit, machine, control_dt, n_sub), pump_law, pump_params,
    )  # fmt: skip


@partial(jax.jit, static_argnames=("circuit", "control_dt", "n_sub", "pump_law"))
def simulate_spool_cycle(
    circuit: ModuleType,
    machine: MachineParams,
    spool: Array,
    theta0: Array,
    speed: Array,
    control_dt: float,
    n_sub: int,
    pump_law: ModuleType | None = None,
    pump_params: object = None,
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """Play the spool commands ``spool`` (n_steps, 3) open loop from rest at ``theta0``, each held
    over a control interval; the pump as in :func:`simulate_cycle`. Same returns."""
    return _rollout(
        circuit, machine, _playback_source(), spool, theta0, speed, control_dt,
        _substeps(circuit, machine, control_dt, n_sub), pump_law, pump_params,
    )  # fmt: skip


@partial(jax.jit, static_argnames=("circuit", "control_dt", "pump_law", "rtol"))
def reference_cycle(
    circuit: ModuleType,
    machine: MachineParams,
    operator_params: operator.OperatorParams,
    x_ref: Array,
    v_ref: Array,
    theta0: Array,
    speed: Array,
    control_dt: float,
    pump_law: ModuleType | None = None,
    pump_params: object = None,
    rtol: float = REFERENCE_RTOL,
) -> tuple[object, dict[str, Array], dict[str, Array]]:
    """:func:`simulate_cycle` with every control interval solved adaptively (DESIGN.md 3), to
    the relative tolerance ``rtol`` per step.

    The operator and the pump law are sampled at the same instants and their commands held over
    each interval, as in the environment. Call it under ``jax.enable_x64(True)`` with float64
    inputs (:func:`as_float64`) for the float64 reference.
    """

    def advance(plant, command):
        return reference_interval(circuit, machine, plant, command, control_dt, rtol)

    return _rollout(
        circuit, machine, _operator_source(operator_params, control_dt), (x_ref, v_ref), theta0,
        speed, control_dt, advance, pump_law, pump_params,
    )  # fmt: skip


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
    under ``"state"`` and each interval's energies [J] under ``"ledger_step"``, every entry with
    a leading ``n_steps`` axis.
    """

    def interval(carry, command):
        plant, led = carry
        plant, energies = hold_substeps(circuit, machine, plant, command, sim_dt, n_sub)
        record = {**circuit.outputs(machine, plant), "state": plant, "ledger_step": energies}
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
