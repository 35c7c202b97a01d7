"""The shipped learned policies (issue 14 items 3 and 7) and the errors a bad checkpoint gets.

Each shipped checkpoint must be made on this plant's code, from the training config in the
repository, be small, and record an evaluation within the tracking budget; the benchmark's
re-evaluation of each is in tests/test_benchmark.py (it runs them anyway). A checkpoint that does
not fit the env it is asked to drive is refused with the field named, never run as a zero policy.
"""

import json
import shutil

import pytest
import yaml

from baselines import LEARNED, STRATEGIES
from baselines.learned import CONFIG_FILE, EVALUATION_FILE, checkpoint_dir, train_config_path
from baselines.tuned import within_budget
from controllers import policy
from excavator_env.fingerprint import code_fingerprint
from excavator_env.params import MACHINES
from experiments.evaluate import load_controller, load_shipped
from experiments.retrain_shipped import MAX_SHIPPED_BYTES, SHIPPED_FILES, TRAINING_FILE
from experiments.train_config import TrainConfig

SHIPPED = [(s, m) for s in LEARNED for m in MACHINES]
TRAINING_WALL_LIMIT = 15 * 60  # [s] issue 14: each shipped policy trains in 15 minutes here


@pytest.mark.parametrize(("strategy", "machine"), SHIPPED)
def test_each_shipped_policy_is_made_on_this_plant_from_its_config(strategy, machine):
    directory = checkpoint_dir(strategy, machine)
    meta = json.loads((directory / policy.METADATA_FILE).read_text())
    assert meta["code_fingerprint"] == code_fingerprint(), (
        f"{directory} was made on plant code {meta['code_fingerprint']}, the plant is "
        f"{code_fingerprint()}: run python experiments/retrain_shipped.py"
    )
    for name in SHIPPED_FILES:
        assert (directory / name).stat().st_size < MAX_SHIPPED_BYTES, name
    shipped = TrainConfig.model_validate(yaml.safe_load((directory / CONFIG_FILE).read_text()))
    source = TrainConfig.model_validate(yaml.safe_load(train_config_path(strategy, machine)
                                                       .read_text()))  # fmt: skip
    assert shipped == source, f"{directory}: trained from another config than {source}"
    assert (meta["machine"], meta["circuit"], meta["action_mode"], meta["cycle"]) == (
        machine, STRATEGIES[strategy].circuit, STRATEGIES[strategy].action_mode, "jcmas_digging"
    )  # fmt: skip
    record = json.loads((directory / EVALUATION_FILE).read_text())
    assert not record["terminated"] and within_budget(record["tracking"])
    training = json.loads((directory / TRAINING_FILE).read_text())
    assert training["wall_s"] <= TRAINING_WALL_LIMIT and training["code_fingerprint"] == (
        meta["code_fingerprint"]
    )  # fmt: skip


@pytest.fixture
def shipped_copy(tmp_path):
    """A copy of one shipped checkpoint to break."""
    directory = tmp_path / "checkpoint"
    shutil.copytree(checkpoint_dir("learned_pump", "jcb_micro"), directory)
    return directory


def _edit_metadata(directory, **changes):
    path = directory / policy.METADATA_FILE
    meta = json.loads(path.read_text())
    path.write_text(json.dumps({**meta, **changes}))


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"code_fingerprint": "0" * 16}, "code_fingerprint: made on plant code '0000"),
        ({"code_fingerprint": None}, "code_fingerprint: made on plant code None"),
        ({"action_mode": "pump_valves"}, "action_size: checkpoint 1, env 4"),
        ({"observation_size": 31}, "layer 0 has shapes"),
        ({"action_size": 4}, "1 outputs for 4 actions"),
        ({"sim_dt": 0.001}, "sim_dt: checkpoint 0.001, env 0.002"),
        ({"format": "excavator-gym/policy/v0"}, "format 'excavator-gym/policy/v0'"),
    ],
)  # fmt: skip
def test_a_checkpoint_that_does_not_fit_is_refused_by_name(shipped_copy, changes, named):
    _edit_metadata(shipped_copy, **changes)
    step_sizes = (0.02, 0.002)  # the env asked for: the benchmark's default step sizes
    with pytest.raises(ValueError, match=named):
        load_controller(str(shipped_copy), step_sizes=step_sizes)


@pytest.mark.parametrize(
    ("changes", "named"),
    [({"circuit": "open_centre"}, "circuit: checkpoint 'open_centre', strategy 'learned_pump'"),
     ({"action_mode": "pump_valves"}, "action_size: checkpoint 1, env 4")],
)  # fmt: skip
def test_a_checkpoint_of_another_strategy_is_refused(shipped_copy, changes, named):
    _edit_metadata(shipped_copy, **changes)
    with pytest.raises(ValueError, match=named):
        load_shipped("learned_pump", "jcb_micro", "jcmas_digging", (0.02, 0.002),
                     str(shipped_copy))  # fmt: skip


def test_a_checkpoint_for_another_machine_is_refused(shipped_copy):
    with pytest.raises(ValueError, match="machine: checkpoint 'jcb_micro', env 'casoli_9t'"):
        load_controller(str(shipped_copy), machine="casoli_9t")


@pytest.mark.parametrize("name", [policy.WEIGHTS_FILE, policy.METADATA_FILE])
def test_a_missing_or_corrupt_file_is_named(shipped_copy, name):
    (shipped_copy / name).write_bytes(b"\x00not a checkpoint")
    with pytest.raises(ValueError, match=f"corrupt {name}"):
        load_controller(str(shipped_copy))
    (shipped_copy / name).unlink()
    with pytest.raises(ValueError, match=f"no {name}"):
        load_controller(str(shipped_copy))
