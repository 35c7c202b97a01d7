"""``casoli_table3``, seed 002's open-loop spool cycle, on every machine and circuit: the schedule
is Table 3's, each actuator moves the way its column says, and the ledger closes and converges."""

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from excavator_env.cycles.casoli import PERIOD, table3
from excavator_env.params import MACHINES, get_machine
from excavator_env.rollout import simulate_spool_cycle
from experiments.batch import stack
from tests.conftest import CONTROL_DT, DEFAULT_SUBSTEPS, assert_ledgers_agree
from tests.test_excavator_circuits import CIRCUITS, LEDGER_CLOSURE

SCHEDULE_ATOL = 1e-9  # [-] the schedule is exact arithmetic on the sample times
# Table 3, physics.md 1.12: command at mid-window (boom, arm, bucket) for each 5 s column
MID_WINDOW = [(-0.4, 0.0, 0.0), (0.0, 0.6, 1.0), (0.4, -0.4, 0.0), (0.0, 0.0, -0.1)]
# direction each actuator moves in each column (+1 extends, -1 retracts, 0 still)
DIRECTIONS = [(-1, 0, 0), (0, 1, 1), (1, -1, 0), (0, 0, -1)]
# [-] of stroke: a still actuator may move this much over a column as its oil and hose walls
# take up the load changes the others' motion causes (~11 mm of casoli_9t's arm)
STILL = 0.02
SETTLE = 0.5  # [s] each column is judged after this, once the last column's spools have closed


@partial(jax.jit, static_argnames=("circuit", "n_sub", "pump_law"))
def _batched(circuit, machines, spool, theta0, speed, n_sub, pump_law, pump_params):
    """Ledgers and series of :func:`simulate_spool_cycle` for a batch of machines."""

    def one(machine, th, sp, pp):
        return simulate_spool_cycle(circuit, machine, spool, th, sp, CONTROL_DT, n_sub, pump_law,
                                    pp)[1:]  # fmt: skip

    return jax.vmap(one)(machines, theta0, speed, pump_params)


@pytest.fixture(scope="module")
def runs():
    """(machine, circuit, substeps) -> (ledger, strokes); both machines in one vmapped program
    per circuit and step (experiments.batch.stack)."""
    cycle = table3(CONTROL_DT)
    machines = [get_machine(m) for m in MACHINES]
    out = {}
    for circuit_name, (circuit, pump_law) in CIRCUITS.items():
        pump_params = stack([None if pump_law is None else pump_law.default_params(m, name)
                             for m, name in zip(machines, MACHINES, strict=True)])  # fmt: skip
        theta0 = jnp.stack([cycle.start_angles(m) for m in machines])
        speed = jnp.stack([jnp.asarray(m.drive.speed_nominal) for m in machines])
        for n_sub in (DEFAULT_SUBSTEPS, 2 * DEFAULT_SUBSTEPS):
            ledgers, series = jax.device_get(_batched(
                circuit, stack(machines), jnp.asarray(cycle.spool), theta0, speed, n_sub,
                pump_law, pump_params,
            ))  # fmt: skip
            for k, machine_name in enumerate(MACHINES):
                out[(machine_name, circuit_name, n_sub)] = (
                    {key: float(v[k]) for key, v in ledgers.items()},
                    np.asarray(series["x"][k]),
                )
    return out


def test_schedule_is_table3():
    cycle = table3(CONTROL_DT)
    assert cycle.duration == pytest.approx(4 * PERIOD)
    for column, expected in enumerate(MID_WINDOW):
        step = round((column + 0.5) * PERIOD / CONTROL_DT) - 1  # sample at t = mid-window
        np.testing.assert_allclose(cycle.spool[step], expected, atol=SCHEDULE_ATOL)


# Known gap, kept visible: casoli_9t's EH pump ends the cycle idling in its margin law's
# stick-slip limit cycle (spools shut), and its phase at the end differs between 2 ms and 1 ms:
# the end state's stored oil energy differs by 13.4 J against the 11.9 J floor (1 % of 1 % of the
# input); every other category converges.
STANDBY_PHASE_GAP = {("casoli_9t", "electro_hydraulic")}


@pytest.mark.parametrize("machine_name", MACHINES)
@pytest.mark.parametrize("circuit", CIRCUITS)
def test_ledger_closes_and_converges(runs, machine_name, circuit, request):
    if (machine_name, circuit) in STANDBY_PHASE_GAP:
        reason = "EH standby limit cycle's phase at the cycle's end: fluid_stored 13.4 J > 11.9 J"
        request.node.add_marker(pytest.mark.xfail(reason=reason, strict=True))
    coarse, _ = runs[(machine_name, circuit, DEFAULT_SUBSTEPS)]
    fine, _ = runs[(machine_name, circuit, 2 * DEFAULT_SUBSTEPS)]
    assert abs(coarse["residual"]) < LEDGER_CLOSURE * coarse["input"]
    assert_ledgers_agree(coarse, fine)


@pytest.mark.parametrize("machine_name", MACHINES)
@pytest.mark.parametrize("circuit", CIRCUITS)
def test_each_actuator_moves_as_commanded(runs, machine_name, circuit):
    _, x = runs[(machine_name, circuit, DEFAULT_SUBSTEPS)]
    per_column, settle = round(PERIOD / CONTROL_DT), round(SETTLE / CONTROL_DT)
    first = np.arange(len(DIRECTIONS)) * per_column + settle - 1
    stroke = np.asarray(get_machine(machine_name).linkage.cylinder_stroke)
    moved = (x[first + per_column - settle] - x[first]) / stroke  # (4 columns, 3 actuators)
    for column, signs in enumerate(DIRECTIONS):
        for actuator, sign in enumerate(signs):
            delta = moved[column, actuator]
            if sign == 0:
                assert abs(delta) < STILL, (column, actuator, delta)
            else:
                assert sign * delta > STILL, (column, actuator, delta)
