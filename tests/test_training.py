"""``excavator-gym train`` and ``evaluate``: every file written, bit-identical reruns, resume,
strict configs, checkpoints refused for another env; SB3 PPO and SAC and rl-zoo3 smoke runs
(a few updates each; long runs are scripts)."""

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from controllers import policy
from experiments.cli import main

JAX_CONFIG = "experiments/configs/train/jax_ppo_pump.yaml"
SMOKE_STEPS = 20000  # the acceptance run: one iteration of 1,024 envs x 32 steps
EVAL_FILES = ("config.resolved.yaml", "manifest.json", "eval.json", "checkpoint/policy.json",
              "checkpoint/policy.safetensors")  # fmt: skip


def _train(out, config=JAX_CONFIG, *sets):
    overrides = [f"train.total_steps={SMOKE_STEPS}", *sets]
    args = ["train", "--config", config, "--out", str(out)]
    for item in overrides:
        args += ["--set", item]
    assert main(args) == 0


def _tags(out):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for root, _, files in os.walk(os.path.join(out, "tb")):
        if any(f.startswith("events.out") for f in files):
            acc = EventAccumulator(root)
            acc.Reload()
            tags |= set(acc.Tags()["scalars"])
    return tags


@pytest.fixture(scope="module")
def jax_runs(tmp_path_factory):
    """Two jax_ppo runs of the shipped config with the same seed."""
    runs = [tmp_path_factory.mktemp(f"jax{i}") for i in range(2)]
    for out in runs:
        _train(out)
    return runs


def test_jax_ppo_writes_every_file_and_reruns_bit_identically(jax_runs):
    first = jax_runs[0]
    for name in EVAL_FILES:
        assert os.path.isfile(first / name), name
    assert {"train/policy_loss", "train/value_loss", "eval/input_J", "eval/share_pav",
            "eval/tracking_rms_share"} <= _tags(first)  # fmt: skip
    weights = [(out / "checkpoint/policy.safetensors").read_bytes() for out in jax_runs]
    assert weights[0] == weights[1]
    records = [json.loads((out / "eval.json").read_text()) for out in jax_runs]
    assert records[0]["energy_J"] == records[1]["energy_J"]
    manifest = json.loads((first / "manifest.json").read_text())
    assert manifest["config_sha256"] == records[0]["config_sha256"]
    assert records[0]["tracking"]["rms_share_of_stroke"] < 0.03 and not records[0]["terminated"]


# [-] of input: seed 0 of a seed-batched program and seed 0 alone differ in how XLA batches the
# same sums (tests/test_jax_ppo.py), which moves the evaluated episode's energies by about this
SEED_SWEEP_RTOL = 1e-3


def test_a_sweep_over_seeds_trains_each_seed_as_it_would_alone(jax_runs, tmp_path):
    """A train sweep over two jax_ppo seeds runs as one seed-batched program; seed 0's run
    directory holds what ``train`` alone writes, and its evaluation what that run's is."""
    from experiments.sweeps import run_sweep

    sweep = {"base": {"kind": "train", "config": os.path.abspath(JAX_CONFIG),
                      "set": {"train.total_steps": SMOKE_STEPS}},
             "seeds": [0, 5], "metrics": ["energy_J.input", "episode_return"]}  # fmt: skip
    path = tmp_path / "seeds.yaml"
    path.write_text(yaml.safe_dump(sweep))
    rows = run_sweep(str(path), [], str(tmp_path / "out"), progress=False)["trials"]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert rows[0]["wall_s"] == rows[1]["wall_s"]  # one group: one program
    for name in EVAL_FILES:
        assert os.path.isfile(tmp_path / "out" / rows[0]["run_dir"] / name), name
    alone = json.loads((jax_runs[0] / "eval.json").read_text())
    assert rows[0]["metrics"]["energy_J.input"] == pytest.approx(alone["energy_J"]["input"],
                                                                 rel=SEED_SWEEP_RTOL)  # fmt: skip
    assert rows[1]["metrics"]["energy_J.input"] != rows[0]["metrics"]["energy_J.input"]


def test_evaluate_reproduces_eval_json_and_refuses_another_machine(jax_runs, tmp_path):
    run = jax_runs[0]
    assert main(["evaluate", str(run / "checkpoint"), "--out", str(tmp_path / "e")]) == 0
    again = json.loads((tmp_path / "e" / "result.json").read_text())
    assert again["energy_J"] == json.loads((run / "eval.json").read_text())["energy_J"]
    rows = np.genfromtxt(tmp_path / "e" / "timeseries.csv", delimiter=",", names=True)
    assert len(rows) == again["steps"]
    with pytest.raises(ValueError, match="machine: checkpoint 'jcb_micro', env 'casoli_9t'"):
        from experiments.evaluate import evaluate

        evaluate(str(run / "checkpoint"), str(tmp_path / "x"), machine="casoli_9t")


def test_a_checkpoint_of_other_plant_parameters_is_refused(jax_runs, tmp_path):
    directory = tmp_path / "stale"
    controller, meta = policy.load(str(jax_runs[0] / "checkpoint"))
    policy.save(str(directory), controller, {**meta, "plant_sha256": "0" * 64})
    from experiments.evaluate import evaluate

    with pytest.raises(ValueError, match="plant_sha256"):
        evaluate(str(directory), str(tmp_path / "x"))


def test_resume_continues_from_the_last_checkpoint(jax_runs, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(jax_runs[0], run)
    progress = json.loads((run / "progress.json").read_text())
    assert main(["train", "--resume", str(run), "--set", "train.total_steps=60000"]) == 0
    after = json.loads((run / "progress.json").read_text())
    assert after["steps"] > progress["steps"] >= SMOKE_STEPS
    assert after["wall_s"] > progress["wall_s"] > 0.0  # the resumed run's time adds to the first's
    meta = json.loads((run / "checkpoint/policy.json").read_text())
    assert meta["trained_steps"] == after["steps"]


@pytest.mark.parametrize(
    ("override", "key"),
    [("env.action_mode=bogus", "action_mode"), ("algorithm.n_epochs=0", "n_epochs"),
     ("train.total_steps=-5", "total_steps"), ("algorithm.nope=1", "nope"),
     ("algorithm.name=dqn", "name"), ("env.reward.weights.actuator_work=3", "actuator_work")],
)  # fmt: skip
def test_bad_configs_name_the_key_and_write_nothing(tmp_path, capsys, override, key):
    out = tmp_path / "never"
    code = main(["train", "--config", JAX_CONFIG, "--set", override, "--out", str(out)])
    assert code == 2 and key in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("config", ["sb3_ppo_pump.yaml", "sb3_sac_pump.yaml"])
def test_sb3_trains_exports_and_evaluates_as_jax(tmp_path, config):
    out = tmp_path / "run"
    path = f"experiments/configs/train/{config}"
    sets = ["train.num_envs=16", "train.eval_every=2000", "train.total_steps=4000"]
    if "ppo" in config:
        sets += ["algorithm.n_steps=64", "algorithm.batch_size=256"]
    else:
        sets += ["algorithm.learning_starts=500"]
    args = ["train", "--config", path, "--out", str(out)]
    for item in sets:
        args += ["--set", item]
    assert main(args) == 0
    for name in (*EVAL_FILES, "sb3/model.zip", "sb3/vecnormalize.pkl"):
        assert os.path.isfile(out / name), name
    assert "eval/input_J" in _tags(out)
    assert main(["evaluate", str(out / "checkpoint"), "--out", str(tmp_path / "e")]) == 0
    again = json.loads((tmp_path / "e" / "result.json").read_text())
    assert again["energy_J"] == json.loads((out / "eval.json").read_text())["energy_J"]


def test_rl_zoo3_trains_and_its_model_evaluates(tmp_path):
    """rl-zoo3 as a client on the batched VecEnv (``python -m excavator_env.zoo``): its train
    script on the shipped hyperparameters for two updates, every episode's ledger in its monitor
    CSV, then its saved model, exported with its VecNormalize statistics, run by the JAX
    evaluator."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from excavator_env.envs.sb3 import ExcavatorVecEnv
    from experiments.evaluate import evaluate
    from experiments.train_config import TrainConfig
    from experiments.trainers.sb3 import export_policy

    with open("experiments/configs/rl_zoo3/ppo.yml") as fh:
        kwargs = yaml.safe_load(fh)["excavator_env/Excavator-v0"]["env_kwargs"]
    # rl-zoo3's --env-kwargs replace the file's: all of them, and episodes that start anywhere
    # in the cycle, so that some end within the run
    given = [f"{k}:{v!r}" for k, v in kwargs.items()] + ["randomisation:dict(start_offset=787)"]
    cmd = [sys.executable, "-m", "excavator_env.zoo", "train", "--algo", "ppo", "--env",
           "excavator_env/Excavator-v0", "--conf-file", "experiments/configs/rl_zoo3/ppo.yml",
           "-f", str(tmp_path), "-n", "1024", "--seed", "0", "--eval-freq", "-1",
           "--env-kwargs", *given, "-params", "n_steps:64", "batch_size:128"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, timeout=600)
    run = tmp_path / "ppo" / "excavator_env-Excavator-v0_1"
    # one batched VecEnv: rl-zoo3 built one Monitor, which holds every env's episodes
    assert [p.name for p in run.glob("*.monitor.csv")] == ["0.monitor.csv"]
    with open(run / "0.monitor.csv") as fh:
        episodes = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    assert episodes and all(float(e["ledger/input"]) > float(e["ledger/pav"]) for e in episodes)
    from excavator_env.envs.gym_env import ExcavatorEnv

    vec = ExcavatorVecEnv(env=ExcavatorEnv(**kwargs), num_envs=1)
    normalize = VecNormalize.load(str(run / "excavator_env-Excavator-v0" / "vecnormalize.pkl"), vec)
    model = PPO.load(str(run / "excavator_env-Excavator-v0.zip"), device="cpu")
    assert model.num_timesteps >= 1024
    config = TrainConfig.model_validate({"env": kwargs, "algorithm": {"name": "sb3_ppo"}})
    from experiments.train import checkpoint_metadata, env_and_params

    core, _, evaluation = env_and_params(config)
    directory = str(tmp_path / "checkpoint")
    policy.save(directory, export_policy(model, normalize, "tanh"),
                checkpoint_metadata(config, core, evaluation, model.num_timesteps))  # fmt: skip
    record = evaluate(directory, str(tmp_path / "e"))
    assert record["steps"] > 0 and np.isfinite(record["energy_J"]["input"])
