"""Every circuit on every machine over the JCMAS cycles: tracking, ledger, convergence, margin,
and input energy of open centre against load sensing on the same cycles.

jcb_micro's open-centre runs come from conftest (its Table 5 tests share them)."""

import jax.numpy as jnp
import numpy as np
import pytest

from baselines import DEFAULT_STRATEGY
from controllers import pump_margin
from excavator_env.circuits import electro_hydraulic, load_sensing, open_centre
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.params import MACHINES, get_machine
from excavator_env.rollout import SETTLE_INTERVALS, settle, simulate_open_loop
from experiments.benchmark import run_batch
from experiments.config import RunConfig
from tests.conftest import CONTROL_DT, DEFAULT_SUBSTEPS, assert_ledgers_agree

CYCLES = ("jcmas_digging", "jcmas_levelling")
CIRCUITS = {
    "open_centre": (open_centre, None),
    "load_sensing": (load_sensing, None),
    "electro_hydraulic": (electro_hydraulic, pump_margin),
}
CASES = [
    (m, c) for m in MACHINES for c in CIRCUITS if (m, c) != ("jcb_micro", "open_centre")
]  # fmt: skip
LEDGER_CLOSURE = 0.005  # DESIGN.md section 4
TRACKING_RMS, TRACKING_MAX = 0.03, 0.10  # DESIGN.md section 5
MARGIN_RTOL = 0.05  # issue 3: margin within 5 % of its set point, plus the modelled droop


@pytest.fixture(scope="module")
def runs(cycle_runs):
    """(machine, circuit, cycle, substeps) -> (cycle, ledger, strokes); convergence runs at
    1 ms for jcmas_digging only (levelling's is jcb_micro's open centre, in conftest)."""
    out = {
        ("jcb_micro", "open_centre", name, n): (
            cycle,
            ledger,
            series["x"],
            series["p_pump"],
            series["ledger_step"]["hoses"],
        )
        for (name, n), (cycle, ledger, series) in cycle_runs.items()
    }
    # one vmapped program per circuit and step (experiments.benchmark.run_batch): both machines
    # and cycles in one batch
    for circuit_name in CIRCUITS:
        for n_sub in (DEFAULT_SUBSTEPS, 2 * DEFAULT_SUBSTEPS):
            keys = [
                (m, circuit_name, name, n_sub)
                for m, c in CASES
                if c == circuit_name
                for name in CYCLES
                if n_sub == DEFAULT_SUBSTEPS or name == "jcmas_digging"
            ]
            configs = [RunConfig(machine={"name": m}, strategy=DEFAULT_STRATEGY[c], cycle=name,
                                 integrator={"sim_dt": CONTROL_DT / n})
                       for m, c, name, n in keys]  # fmt: skip
            for key, run in zip(keys, run_batch(configs), strict=True):
                out[key] = (run.cycle, run.ledger, run.series["x"], run.series["p_pump"],
                            run.series["energy_hoses"])  # fmt: skip
    return out


@pytest.mark.parametrize(("machine_name", "circuit"), CASES)
def test_ledger_closes_and_converges_on_digging(runs, machine_name, circuit):
    _, coarse, *_ = runs[(machine_name, circuit, "jcmas_digging", DEFAULT_SUBSTEPS)]
    _, fine, *_ = runs[(machine_name, circuit, "jcmas_digging", 2 * DEFAULT_SUBSTEPS)]
    assert abs(coarse["residual"]) < LEDGER_CLOSURE * coarse["input"]
    assert_ledgers_agree(coarse, fine)


@pytest.mark.parametrize(("machine_name", "circuit"), CASES)
@pytest.mark.parametrize("name", CYCLES)
def test_operator_tracks(runs, machine_name, circuit, name):
    cycle, ledger, x, *_ = runs[(machine_name, circuit, name, DEFAULT_SUBSTEPS)]
    stroke = np.asarray(get_machine(machine_name).linkage.cylinder_stroke)
    err = x - cycle.x_ref
    assert np.all(np.sqrt(np.mean(err**2, axis=0)) <= TRACKING_RMS * stroke)
    assert np.all(np.max(np.abs(err), axis=0) <= TRACKING_MAX * stroke)
    assert abs(ledger["residual"]) < LEDGER_CLOSURE * ledger["input"]


HOSE_FLOAT = 1e-6  # [J] float32 rounding of an interval's sum of ten non-negative step losses


@pytest.mark.parametrize(("machine_name", "circuit"), [*CASES, ("jcb_micro", "open_centre")])
@pytest.mark.parametrize("name", CYCLES)
def test_hose_losses_are_never_negative(runs, machine_name, circuit, name):
    """Each line's drop is charged on the flow through it: dp(q) q >= 0 at every step."""
    hoses = runs[(machine_name, circuit, name, DEFAULT_SUBSTEPS)][4]
    assert np.min(hoses) >= -HOSE_FLOAT, np.min(hoses)


@pytest.mark.parametrize("machine_name", MACHINES)
@pytest.mark.parametrize("name", CYCLES)
def test_open_centre_takes_more_input_than_load_sensing(runs, machine_name, name):
    _, fixed_pump, *_ = runs[(machine_name, "open_centre", name, DEFAULT_SUBSTEPS)]
    _, ls, *_ = runs[(machine_name, "load_sensing", name, DEFAULT_SUBSTEPS)]
    assert fixed_pump["input"] > ls["input"]


def _fc_band(machine) -> float:
    """[Pa] the FC's proportional band, its droop: spring gradient over its underlap."""
    return machine.ls.regulator.margin_gradient * machine.ls.pump.underlap


@pytest.mark.parametrize("machine_name", MACHINES)
def test_margin_while_lifting_the_boom(machine_name):
    """A steady boom lift: delivery minus LS within 5 % of the set margin plus the FC's band."""
    machine = get_machine(machine_name)
    cycle = get_cycle("jcmas_digging", machine, CONTROL_DT)
    theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
    state0 = load_sensing.initial_state(machine, theta0)
    n = 50  # 1 s; the last 0.4 s are steady
    commands = load_sensing.Command(
        spool=jnp.broadcast_to(jnp.array([0.5, 0.0, 0.0]), (n, 3)),
        speed=jnp.full(n, machine.drive.speed_nominal),
        displacement=jnp.ones(n),  # every command field carries the time axis
    )
    _, _, series = simulate_open_loop(
        load_sensing, machine, state0, commands, CONTROL_DT / DEFAULT_SUBSTEPS, DEFAULT_SUBSTEPS
    )
    margin = np.asarray(series["p_pump"] - series["p_ls"])[-20:].mean()
    reg = machine.ls.regulator
    band = _fc_band(machine)
    assert abs(margin - reg.margin) <= MARGIN_RTOL * reg.margin + band
    assert np.asarray(series["v"])[-20:, 0].mean() > 0.0


START_WINDOW = 25  # [control intervals] issue 13: no start transient in the first 0.5 s
# [Pa] the EH margin law's standby is a stick-slip limit cycle: the plate's stiction holds it
# until the law's integral breaks it free (+-0.15 MPa measured on both machines)
EH_STANDBY_BAND = 0.2e6


@pytest.mark.parametrize("machine_name", MACHINES)
@pytest.mark.parametrize("circuit_name", CIRCUITS)
def test_each_cycle_starts_from_standby(runs, machine_name, circuit_name):
    """The first sample is the standby pressure: open centre's as settled four times as long,
    a pump regulated to a margin that margin above tank, each within its regulator's band; no
    baseline reaches the cut-off in the first 0.5 s."""
    machine = get_machine(machine_name)
    circuit = CIRCUITS[circuit_name][0]
    cycle, _, _, p_pump, _ = runs[(machine_name, circuit_name, "jcmas_digging", DEFAULT_SUBSTEPS)]
    reg, p_t = machine.ls.regulator, machine.fluid.p_tank
    band = _fc_band(machine)
    if circuit_name == "open_centre":
        theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
        standby = settle(
            circuit, machine, theta0, CONTROL_DT, DEFAULT_SUBSTEPS, intervals=4 * SETTLE_INTERVALS
        )
        p_standby = float(circuit.outputs(machine, standby)["p_pump"])
        assert abs(p_pump[0] - p_standby) <= band, (p_pump[0], p_standby)
        return
    if circuit_name == "electro_hydraulic":
        band = EH_STANDBY_BAND
    assert abs(p_pump[0] - p_t - reg.margin) <= band, p_pump[0] - p_t
    assert np.max(p_pump[:START_WINDOW]) - p_t < reg.cutoff
