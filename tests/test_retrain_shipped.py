"""``experiments/retrain_shipped.py``: shipping a finished training run into the package, and
the runs it refuses (another config, another plant, stopped early, no recorded wall time).
The training itself is ``excavator-gym train``'s (tests/test_training.py)."""

import json
import shutil

import pytest

from baselines.learned import CONFIG_FILE, EVALUATION_FILE, checkpoint_dir
from controllers.policy import METADATA_FILE, WEIGHTS_FILE
from experiments.retrain_shipped import TRAINING_FILE, main, ship, shipped_config
from experiments.train import BEST_DIR, PROGRESS, resolved_text

POLICY = ("learned_pump", "jcb_micro")
RUN_WALL_S = 123.4  # [s] what the fake run's progress.json says it took


@pytest.fixture
def finished_run(tmp_path):
    """A run directory as ``excavator-gym train`` leaves it, its best/ the shipped checkpoint."""
    run = tmp_path / "run"
    shutil.copytree(checkpoint_dir(*POLICY), run / BEST_DIR)
    config = shipped_config(*POLICY)
    (run / CONFIG_FILE).write_text(resolved_text(config))
    steps = config.train.total_steps
    (run / PROGRESS).write_text(json.dumps({"iterations": 1, "steps": steps, "wall_s": RUN_WALL_S}))
    return run


def test_a_finished_run_of_the_shipped_config_ships_as_it_is(finished_run, tmp_path):
    target = tmp_path / "shipped"
    summary = ship(*POLICY, finished_run, target)
    for name in (WEIGHTS_FILE, METADATA_FILE, EVALUATION_FILE):
        assert (target / name).read_bytes() == (finished_run / BEST_DIR / name).read_bytes()
    assert (target / CONFIG_FILE).read_text() == (finished_run / CONFIG_FILE).read_text()
    assert json.loads((target / TRAINING_FILE).read_text()) == summary
    meta = json.loads((target / METADATA_FILE).read_text())
    assert summary["wall_s"] == RUN_WALL_S and summary["kept_steps"] == meta["trained_steps"]


def _edit_json(path, **changes):
    path.write_text(json.dumps({**json.loads(path.read_text()), **changes}))


def _other_tracking(run):
    text = (run / CONFIG_FILE).read_text()
    (run / CONFIG_FILE).write_text(text.replace("tracking: 0.3", "tracking: 0.2"))


@pytest.mark.parametrize(
    ("spoil", "named"),
    [
        (_other_tracking, r"differs at \['env.reward.tracking'\]"),
        (lambda run: (run / CONFIG_FILE).unlink(), "no config.resolved.yaml"),
        (lambda run: _edit_json(run / BEST_DIR / METADATA_FILE, code_fingerprint="0" * 16),
         "code_fingerprint: made on plant code '0000"),
        (lambda run: _edit_json(run / PROGRESS, steps=1), "stopped at 1 steps of total_steps"),
        (lambda run: _edit_json(run / PROGRESS, wall_s=None), "no wall_s"),
        (lambda run: (run / PROGRESS).unlink(), "no progress.json"),
        (lambda run: shutil.rmtree(run / BEST_DIR), "nothing to ship"),
    ],
)  # fmt: skip
def test_a_run_that_is_not_the_shipped_one_is_refused_by_name(finished_run, tmp_path, spoil,
                                                              named):  # fmt: skip
    spoil(finished_run)
    target = tmp_path / "shipped"
    with pytest.raises((ValueError, RuntimeError), match=named):
        ship(*POLICY, finished_run, target)
    assert not target.exists()


def test_from_run_names_exactly_one_policy(finished_run, capsys):
    with pytest.raises(SystemExit):
        main(["--from-run", str(finished_run)])
    assert "--from-run: name its one policy with --only" in capsys.readouterr().err
