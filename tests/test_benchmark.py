"""The benchmark (issue 5): every baseline and reference on both machines and both JCMAS cycles,
the ideal bound, determinism, the run directory, the HTML report and config errors."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from baselines import BASELINES, BOUND, LEARNED, ORACLES, STRATEGIES, commands
from baselines.learned import EVALUATION_FILE, checkpoint_dir
from baselines.tuned import TUNED_FILE, TUNED_ON
from experiments.benchmark import run_benchmark, write_benchmark
from experiments.config import BenchmarkConfig, load_config
from experiments.report import write_report
from tests.test_excavator_circuits import LEDGER_CLOSURE, TRACKING_MAX, TRACKING_RMS

# the tuned constants', oracles' and policies' shipped figures are replayed here (at the low
# level, an oracle near its tracking budget's edge replays 1.06e-3 of input off: session 26)
pytestmark = pytest.mark.xla_optimised


@pytest.fixture(scope="module")
def benchmark():
    """The default benchmark's records and runs (one compiled program per machine x strategy)."""
    config = load_config(None, [], BenchmarkConfig)
    records, runs = run_benchmark(config, progress=False)
    return config, records, runs


def _simulated(records):
    return [r for r in records if r["kind"] != "bound"]


def _case(records, machine, cycle, strategy):
    (found,) = [r for r in records if (r["machine"], r["cycle"], r["strategy"]) ==
                (machine, cycle, strategy)]  # fmt: skip
    return found


def test_the_default_benchmark_covers_every_strategy_machine_and_cycle(benchmark):
    _, records, _ = benchmark
    cases = {(r["machine"], r["cycle"], r["strategy"]) for r in records}
    assert len(cases) == len(records) == 2 * 2 * 14
    assert set(BASELINES) | set(LEARNED) | set(ORACLES) <= {r["strategy"] for r in records}
    assert {r["kind"] for r in records} == {"baseline", "reference", "learned", "oracle", "bound"}


def test_every_run_tracks_within_the_bound_and_closes_its_ledger(benchmark):
    """Every run closes its ledger; every designed law tracks within DESIGN.md's bound. A
    learned policy's tracking is a result (its own test below, the held-out cycle reported), and
    so is a tuned constant's off the cycle it was tuned on: tuned to the budget's edge on
    digging, it is replayed on levelling as it is (the budget on digging: the replay test)."""
    _, records, _ = benchmark
    for r in _simulated(records):
        name = f"{r['machine']}/{r['strategy']}/{r['cycle']}"
        assert abs(r["energy_J"]["residual"]) < LEDGER_CLOSURE * r["energy_J"]["input"], name
        if r["kind"] == "learned" or ("tuned" in r and r["cycle"] != TUNED_ON):
            continue
        assert r["tracking"]["rms_share_of_stroke"] <= TRACKING_RMS, name
        assert r["tracking"]["max_share_of_stroke"] <= TRACKING_MAX, name


# [-] of input: the tuning ran up to 200 settings in one batch, the benchmark both machines x
# cycles of the baseline and the tuned constant in another;
# batched float32 rollouts agree to about 1e-5 (tests/envs: batched == looped)
REPLAY_RTOL = 1e-4
# [-] of input, a circuit with a margin loop (the LS pump's, the EH pump's PID): the loop grows
# float32 rounding (the batch layout, the CPU's vector width) to about 2e-4 of input over a
# cycle, the more the nearer it runs to its stability limit, where tuned_pump_margin_pid's
# gains sit. Measured in session 22: 1.9e-4 (tuned_load_sensing, casoli_9t) and 2.0e-4
# (tuned_pump_margin_pid, jcb_micro) between the tuning's batch and the benchmark's on one CPU,
# 1.3e-4 between two CPUs' tunings of one value; CI replays on another CPU, so both add up.
# The same gap as LS_BATCH_ROUNDING_GAP below.
MARGIN_LOOP_REPLAY_RTOL = 5e-4


def test_each_tuned_constant_replays_its_tuning_and_beats_its_baseline(benchmark):
    """On digging, a tuned row is its search's best point (same input, within the budget) and
    spends no more than its baseline wherever the baseline tracks within the budget too."""
    config, records, _ = benchmark
    shipped = json.loads(TUNED_FILE.read_text())["strategies"]
    for name, strategy in STRATEGIES.items():
        if not strategy.tuned:
            continue
        for machine in config.machines:
            tuned = _case(records, machine, TUNED_ON, name)
            entry = shipped[name][machine]
            assert tuned["tuned"]["values"] == {e["key"]: e["value"] for e in entry["settings"]}
            assert tuned["tuned"]["on_bound"] == {
                e["key"]: e["on_bound"] for e in entry["settings"]
            }
            assert tuned["within_tracking_budget"], (name, machine, tuned["tracking"])
            margin_loop = strategy.circuit in ("load_sensing", "electro_hydraulic")
            rtol = MARGIN_LOOP_REPLAY_RTOL if margin_loop else REPLAY_RTOL
            assert tuned["energy_J"]["input"] == pytest.approx(
                entry["digging"]["input_J"], rel=rtol
            ), (name, machine)
            baseline = _case(records, machine, TUNED_ON, strategy.tunes)
            if baseline["within_tracking_budget"]:
                assert tuned["energy_J"]["input"] <= baseline["energy_J"]["input"], (name, machine)


# [-] of input: the env and the benchmark run the same float32 plant step in two compiled loops
# (the env's scan over reset/step, the rollout's over intervals); XLA may fuse them differently
ONE_LOOP_RTOL = 1e-5


# The env episode and a single rollout are bit-identical (session 19: both start at the cycle's
# first pose from one standby). The benchmark runs each program as a batch of both cycles, and on
# classic_load_sensing that batch's float32 rounding grows through the LS pump's margin loop to
# 1.7e-4 of input (valves, measured in session 21; fixed_pump_open_centre: 3e-7): a batched-
# against-single gap, kept visible here rather than hidden under a wider ONE_LOOP_RTOL.
LS_BATCH_ROUNDING_GAP = pytest.mark.xfail(
    strict=True, reason="the benchmark's two-cycle batch, 1.7e-4 of input on load sensing"
)


@pytest.mark.parametrize(
    "strategy",
    ["fixed_pump_open_centre", pytest.param("classic_load_sensing", marks=LS_BATCH_ROUNDING_GAP)],
)
def test_the_env_episode_and_the_benchmark_record_agree(benchmark, strategy):
    """A baseline through the env (valves mode, the operator's observed suggestion as the
    action) spends what its benchmark record says, in every ledger category (issue 14 item 5):
    a policy in the benchmark runs in the same closed loop as the env it was trained in."""
    import jax

    from excavator_env.energy import LEDGER_KEYS
    from excavator_env.envs.core import OBS_OPERATOR_SPOOL, Excavator
    from excavator_env.envs.episode import run_episode, stateless
    from experiments.evaluate import host_series

    machine = "jcb_micro"
    record = _case(benchmark[1], machine, TUNED_ON, strategy)
    core = Excavator.make(machine, STRATEGIES[strategy].circuit, TUNED_ON, "valves")
    act, carry0 = stateless(lambda obs: obs[OBS_OPERATOR_SPOOL])
    episode = jax.jit(lambda params: run_episode(core, params, jax.random.PRNGKey(0), act, carry0))
    series = host_series(episode(core.default_params))
    assert not series["terminated"].any()
    assert len(series["x"]) * core.control_dt == pytest.approx(record["duration_s"])
    scale = record["energy_J"]["input"]
    for key in LEDGER_KEYS:
        env_energy = float(series[f"energy_{key}"].sum(dtype="float64"))
        gap = env_energy - record["energy_J"][key]
        assert abs(gap) <= ONE_LOOP_RTOL * scale, (key, env_energy, record["energy_J"][key])


# [-] of input: a policy closes the loop on the pump and the spools at 50 Hz, which carries the
# batched program's float32 differences (about 1e-5) into its commands; measured 2.1e-4 between
# the benchmark's two-cycle batch and the recorded single episode (learned_pump_valves, jcb_micro)
LEARNED_REPLAY_RTOL = 1e-3
# [-] of input: the search scored each schedule in a batch of 192-256 candidates, the benchmark
# replays it in a batch of two cycles (batched against looped steps: about 2e-4, as above)
ORACLE_REPLAY_RTOL = 1e-3
# [share of stroke] the tracking figures of the same replay
REEVALUATION_TRACKING_ATOL = 1e-4


def test_each_shipped_policy_reevaluates_to_its_recorded_evaluation(benchmark):
    """On its training cycle, each learned row is its checkpoint's recorded ``eval.json``
    (issue 14 item 5), within the budget, and the record says what the policy is."""
    config, records, _ = benchmark
    for strategy in LEARNED:
        for machine in config.machines:
            for cycle in config.cycles:
                row = _case(records, machine, cycle, strategy)
                assert row["kind"] == "learned"
                assert row["learned"]["held_out"] == (cycle != TUNED_ON)
                assert row["learned"]["checkpoint"] == f"baselines/policies/{strategy}/{machine}"
            row = _case(records, machine, TUNED_ON, strategy)
            recorded = json.loads((checkpoint_dir(strategy, machine) / EVALUATION_FILE)
                                  .read_text())  # fmt: skip
            assert row["energy_J"]["input"] == pytest.approx(
                recorded["energy_J"]["input"], rel=LEARNED_REPLAY_RTOL
            ), (strategy, machine)
            for key in ("rms_share_of_stroke", "max_share_of_stroke"):
                assert row["tracking"][key] == pytest.approx(
                    recorded["tracking"][key], abs=REEVALUATION_TRACKING_ATOL
                ), (strategy, machine, key)
            assert row["within_tracking_budget"] and not row["terminated"]


def _bounded_by(records, oracle, machine, cycle):
    """The rows an oracle bounds: on its circuit, machine and cycle, commanding no more than it
    does (:func:`baselines.commands`), within the tracking budget."""
    circuit = STRATEGIES[oracle].circuit
    return [r for r in _simulated(records)
            if (r["machine"], r["cycle"]) == (machine, cycle) and r["within_tracking_budget"]
            and STRATEGIES[r["strategy"]].circuit == circuit
            and commands(r["strategy"]) <= commands(oracle)]  # fmt: skip


def test_no_strategy_beats_its_oracle(benchmark):
    """Each oracle replays its search's best within the budget, and no row it bounds spends
    less (issue 14 item 4: a strategy below its oracle means the oracle has not converged)."""
    config, records, _ = benchmark
    for oracle in ORACLES:
        for machine in config.machines:
            for cycle in config.cycles:
                row = _case(records, machine, cycle, oracle)
                name = (oracle, machine, cycle)
                assert row["within_tracking_budget"], (*name, row["tracking"])
                found = row["oracle"]["found_input_J"]
                replayed = row["energy_J"]["input"]
                assert replayed == pytest.approx(found, rel=ORACLE_REPLAY_RTOL), name
                # every strategy starts from the standby at the nominal drive speed (env and
                # rollout alike), so a constant-speed rollout is bounded like the rest
                for other in _bounded_by(records, oracle, machine, cycle):
                    floor = replayed * (1.0 - ORACLE_REPLAY_RTOL)
                    assert other["energy_J"]["input"] >= floor, (other["strategy"], *name)


def test_open_centre_takes_more_input_than_load_sensing(benchmark):
    config, records, _ = benchmark
    for machine in config.machines:
        for cycle in config.cycles:
            oc = _case(records, machine, cycle, "fixed_pump_open_centre")["energy_J"]["input"]
            ls = _case(records, machine, cycle, "classic_load_sensing")["energy_J"]["input"]
            assert oc > ls, (machine, cycle)


def test_the_ideal_bound_is_below_every_strategy(benchmark):
    config, records, _ = benchmark
    for machine in config.machines:
        for cycle in config.cycles:
            bound = _case(records, machine, cycle, BOUND)["energy_J"]["input"]
            assert bound > 0.0
            for r in _simulated(records):
                if (r["machine"], r["cycle"]) == (machine, cycle):
                    assert bound < r["energy_J"]["input"], r["strategy"]


def test_a_fresh_process_gives_identical_numbers(benchmark, tmp_path):
    """The CLI in a new process, on a subset with the same batch (both machines and cycles of
    the LS pump as built and tuned), reproduces the records."""
    _, records, _ = benchmark
    out = tmp_path / "cli"
    sets = ["strategies=[classic_load_sensing,tuned_load_sensing,ideal_bound]"]
    cmd = [sys.executable, "-m", "experiments.cli", "benchmark", "--out", str(out)]
    for item in sets:
        cmd += ["--set", item]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    again = json.loads((out / "results.json").read_text())
    assert len(again) == 2 * 2 * 3
    for r in again:
        assert r == _case(records, r["machine"], r["cycle"], r["strategy"])


def test_the_run_directory_and_its_report(benchmark, tmp_path):
    config, records, runs = benchmark
    write_benchmark(config, records, runs, str(tmp_path))
    names = set(os.listdir(tmp_path))
    assert {"config.resolved.yaml", "manifest.json", "results.json", "results.csv"} <= names
    assert json.loads((tmp_path / "results.json").read_text()) == json.loads(json.dumps(records))
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert len(manifest["config_sha256"]) == 64 and "jax" in manifest["packages"]
    images = sorted(n for n in names if n.endswith(".png"))
    assert "loss_breakdown.png" in images
    assert len([n for n in images if n.startswith("power_")]) == 4
    assert len([n for n in images if n.startswith("sankey_")]) == 4
    assert len([n for n in images if n.startswith("energy_tracking_")]) == 4
    assert len([n for n in images if n.startswith("learned_commands_")]) == 4
    kinds = {row.split(",")[3] for row in (tmp_path / "results.csv").read_text().splitlines()[1:]}
    assert kinds == {"baseline", "reference", "learned", "oracle", "bound"}
    csv_lines = (tmp_path / "results.csv").read_text().strip().splitlines()
    assert len(csv_lines) == 1 + len(records)

    page = write_report(str(tmp_path))
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("no chromium on PATH (.ci/run installs Debian's chromium package)")
    dom = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=10000",
         "--dump-dom", f"file://{page}"],
        check=True, capture_output=True, text=True, timeout=120,
    ).stdout  # fmt: skip
    assert '<table id="results">' in dom
    assert dom.count("<tr>") == 1 + len(records)
    assert f'data-images-rendered="{len(images)}"' in dom


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("machine=jcb_micro", "machine"),  # unknown key (the list is `machines`)
        ("seeds=zero", "seeds"),  # wrong type
        ("strategies=[fast_pump]", "strategies"),
        ("cycles=[casoli_table3]", "cycles"),  # open loop: no reference for the operator
        ("integrator.sim_dt=0.003", "integrator"),  # not a divisor of control_dt
        ("reward.weights.heat=1", "reward.weights.heat"),
    ],
)
def test_a_bad_benchmark_config_names_the_key(override, named):
    with pytest.raises(ValueError, match=named):
        load_config(None, [override], BenchmarkConfig)


def test_the_shipped_configs_load():
    from experiments.config import RunConfig

    folder = os.path.join(os.path.dirname(__file__), "..", "experiments", "configs")
    files = sorted(f for f in os.listdir(folder) if f.endswith(".yaml"))
    assert "benchmark.yaml" in files
    for name in files:
        model = BenchmarkConfig if name == "benchmark.yaml" else RunConfig
        load_config(os.path.join(folder, name), [], model)


def test_report_of_a_directory_without_results_is_an_error(tmp_path):
    with pytest.raises(ValueError, match=r"results\.json"):
        write_report(str(tmp_path))
