"""``excavator-gym sweep``: the smoke sweep on both backends, resume after a kill, failures and
bad inputs (issue 17)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from experiments.cli import main
from experiments.sweeps import run_sweep
from experiments.sweeps.config import METRICS
from experiments.sweeps.plots import pareto_front
from experiments.sweeps.results import TRIAL_FILE

# Ray and the resume test start processes with fork-exec, which execs at once: no JAX thread
# runs in the child (the warning is for a fork that goes on running Python)
pytestmark = pytest.mark.filterwarnings("ignore:os.fork\\(\\) was called:RuntimeWarning")

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "experiments" / "configs" / "sweeps" / "smoke.yaml"
# [-] relative: a Ray trial runs alone, a local one in its group's vmapped batch; float32
# batched and looped steps agree to about this (the figure)
SAME_TRIAL_RTOL = 1e-5
KILL_POLL = 0.02  # [s] how often the resume test looks for the first finished trial
RUN_TIMEOUT = 600  # [s] a CLI sweep of the smoke config takes well under a minute here


def _rows(document: dict) -> dict[str, dict]:
    return {t["id"]: t for t in document["trials"]}


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """The smoke sweep on the local backend (one process) and on a local Ray instance with
    2 CPUs that the test starts."""
    ray = pytest.importorskip("ray")
    local_dir = tmp_path_factory.mktemp("local")
    local = run_sweep(str(SMOKE), [], str(local_dir), workers=1, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        ray_dir = tmp_path_factory.mktemp("ray")
        on_ray = run_sweep(str(SMOKE), [], str(ray_dir), backend="ray", progress=False)
    finally:
        ray.shutdown()
    return (local_dir, local), (ray_dir, on_ray)


def test_the_smoke_sweep_writes_a_row_per_trial(smoke_runs):
    (out, document), _ = smoke_runs
    sweep = yaml.safe_load(SMOKE.read_text())
    trials = document["trials"]
    assert len(trials) == 4
    assert [t["status"] for t in trials] == ["ok"] * 4
    for trial in trials:
        assert set(trial["metrics"]) == set(sweep["metrics"])
        assert trial["config"]["integrator"]["sim_dt"] == trial["axes"]["integrator.sim_dt"]
        speed = trial["config"]["machine"]["params"]["drive.speed_nominal"]
        assert speed == trial["axes"]["machine.params.drive.speed_nominal"]
        record = json.loads((out / trial["run_dir"] / "result.json").read_text())
        assert record["energy_J"]["input"] == trial["metrics"]["energy_J.input"]
    # on either step, the faster drive spends more: its extra flow goes through the PAV
    for sim_dt in sweep["axes"]["integrator.sim_dt"]["grid"]:
        same_step = [t for t in trials if t["axes"]["integrator.sim_dt"] == sim_dt]
        slow, fast = sorted(
            same_step, key=lambda t: t["axes"]["machine.params.drive.speed_nominal"]
        )
        for name in ("energy_J.input", "energy_J.pav"):
            assert slow["metrics"][name] < fast["metrics"][name], (sim_dt, name)
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == 1 + len(trials)
    assert lines[0].split(",")[5:7] == list(sweep["axes"])
    for name in ("pareto.png", "axis_integrator_sim_dt.png"):
        assert (out / name).stat().st_size > 0


def test_ray_gives_the_local_backends_numbers(smoke_runs):
    (_, local), (_, on_ray) = smoke_runs
    local_rows, ray_rows = _rows(local), _rows(on_ray)
    assert local_rows.keys() == ray_rows.keys()
    for trial_id, row in ray_rows.items():
        assert row["backend"] == "ray" and row["status"] == "ok"
        assert row["config"] == local_rows[trial_id]["config"]
        for name, value in row["metrics"].items():
            expected = local_rows[trial_id]["metrics"][name]
            assert value == pytest.approx(expected, rel=SAME_TRIAL_RTOL), (trial_id, name)


def test_a_killed_sweep_resumes_with_the_trials_it_did_not_finish(smoke_runs, tmp_path):
    """The CLI killed once a trial has finished; started again with the same --out, it runs
    only the unfinished groups and ends with the uninterrupted run's numbers."""
    (_, uninterrupted), _ = smoke_runs
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "experiments.cli", "sweep", "--config", str(SMOKE),
               "--out", str(out), "--workers", "1"]  # fmt: skip
    # the environment holds the suite's compile cache (tests/conftest.py): the CLI loads the
    # fixture's programs
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE)  # fmt: skip
    deadline = time.monotonic() + RUN_TIMEOUT
    while not list(out.glob(f"trials/*/{TRIAL_FILE}")):
        assert process.poll() is None, process.stderr.read().decode()
        assert time.monotonic() < deadline
        time.sleep(KILL_POLL)
    process.send_signal(signal.SIGKILL)
    process.wait()
    kept = {p.parent.name: p.stat().st_mtime_ns for p in out.glob(f"trials/*/{TRIAL_FILE}")}
    assert 0 < len(kept) < 4
    assert not (out / "results.json").exists()
    subprocess.run(command, cwd=ROOT, env=env, check=True, timeout=RUN_TIMEOUT,
                   capture_output=True)  # fmt: skip
    resumed = json.loads((out / "results.json").read_text())
    for trial_id, mtime in kept.items():  # not run again
        assert (out / "trials" / trial_id / TRIAL_FILE).stat().st_mtime_ns == mtime
    expected = _rows(uninterrupted)
    for trial_id, row in _rows(resumed).items():
        assert row["status"] == "ok"
        assert row["metrics"] == expected[trial_id]["metrics"], trial_id


def test_a_failing_trial_is_recorded_and_the_others_run(tmp_path, monkeypatch):
    """A group whose program raises is retried trial by trial: the failing trial's row holds
    its error, the others their metrics (the simulation stands in for one that fails on a
    value no validation can see)."""
    import experiments.sweeps.trials as trials

    def simulate(configs):
        speeds = [c.machine.params["drive.speed_nominal"] for c in configs]
        if 125.0 in speeds:
            raise FloatingPointError("the solve diverged")
        return [{"energy_J": {"input": s, "pav": 0.0}, "tracking": {"rms_share_of_stroke": 0.0}}
                for s in speeds]  # fmt: skip

    monkeypatch.setattr(trials, "_run_records", simulate)
    document = run_sweep(str(SMOKE), [], str(tmp_path), workers=1, progress=False)
    status = {t["axes"]["machine.params.drive.speed_nominal"]: t for t in document["trials"]}
    assert status[125.0]["status"] == "error"
    assert "FloatingPointError: the solve diverged" in status[125.0]["error"]
    assert status[110.0]["status"] == "ok"
    assert status[110.0]["metrics"]["energy_J.input"] == 110.0
    assert "the solve diverged" in (tmp_path / "results.csv").read_text()


def _sweep_file(tmp_path: Path, **changes) -> str:
    sweep = yaml.safe_load(SMOKE.read_text())
    sweep["base"]["config"] = str(ROOT / "experiments" / "configs" / "fixed_pump_open_centre.yaml")
    for key, value in changes.items():
        if value is None:
            sweep.pop(key)
        else:
            sweep[key] = value
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(sweep))
    return str(path)


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"budget": 3}, "budget"),
        ({"axes": {"integrator.sim_step": {"grid": [0.002]}}}, "integrator.sim_step"),
        ({"axes": {"controller.gain_scale": {"grid": [2.0]}}}, "controller"),  # no pump law
        ({"axes": {"machine.params.pump.no_such": {"grid": [1.0]}}}, "machine.params.pump.no_such"),
        ({"axes": {"seed": {"grid": []}}}, "grid: empty"),
        ({"axes": {}}, "axes: empty"),
        ({"axes": {"integrator.sim_dt": {"uniform": [0.004, 0.002]}}}, "low < high"),
        ({"axes": {"integrator.sim_dt": {"grid": [0.003]}}}, "trial_0000"),
        ({"metrics": ["energy_J.inptu"]}, "energy_J.inptu"),
        ({"asha": {"metric": "energy_J.input"}}, "asha"),
    ],
)
def test_bad_sweep_configs_are_errors_naming_the_key(tmp_path, changes, named, capsys):
    """Each error leaves the run directory unwritten and names what is wrong."""
    out = tmp_path / "out"
    assert main(["sweep", "--config", _sweep_file(tmp_path, **changes), "--out", str(out)]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


def test_bad_command_lines_are_errors(tmp_path, capsys):
    config = _sweep_file(tmp_path)
    for argv, named in (
        (["--backend", "dask"], "--backend"),
        (["--address", "ray://head:10001"], "--address"),
        (["--workers", "0"], "--workers"),
        (["--set", "axes.seed.grid=[]"], "grid: empty"),
    ):
        assert main(["sweep", "--config", config, "--out", str(tmp_path / "o"), *argv]) == 2
        assert named in capsys.readouterr().err, argv
    other = tmp_path / "other"
    other.mkdir()
    (other / "manifest.json").write_text(json.dumps({"sweep_sha256": "another"}))
    assert main(["sweep", "--config", config, "--out", str(other)]) == 2
    assert "holds another sweep" in capsys.readouterr().err


def test_the_pareto_front_keeps_only_undominated_points():
    points = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [4.0, 1.0], [2.0, 2.0]])
    assert pareto_front(points).tolist() == [True, True, False, True, True]


def test_every_metric_names_a_number_of_a_result_record():
    record = json.loads((ROOT / "baselines/policies/learned_pump/jcb_micro/eval.json").read_text())
    from experiments.sweeps.trials import metric_value

    for name in METRICS:
        assert np.isfinite(metric_value(record, name)), name


@pytest.mark.parametrize("path", sorted(SMOKE.parent.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_sweep_config_expands_into_valid_trials(path):
    """The shipped examples validate against their base configs, as `sweep` checks before it
    runs anything (nothing runs here)."""
    from experiments.sweeps.config import expand, load_sweep

    sweep, base = load_sweep(str(path), [])
    trials = expand(sweep, base)
    assert len(trials) >= 2 and len({t.id for t in trials}) == len(trials)
