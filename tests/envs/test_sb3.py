"""The SB3 VecEnv as SB3's own envs behave: the episode's ledger in the infos (VecMonitor,
Monitor's CSV, the TensorBoard callback), step infos on request, and get_attr, env_method and
env_is_wrapped as DummyVecEnv's. SB3 and torch are imported inside the tests."""

import csv
import warnings

import numpy as np
import pytest

import excavator_env  # noqa: F401  (registers the env id)
from excavator_env.energy import LEDGER_KEYS
from excavator_env.envs import ENV_ID
from excavator_env.envs.core import with_references
from excavator_env.envs.gym_env import LEDGER_INFO_KEYS, ExcavatorEnv

SHORT = 20  # [control steps] episodes cut to this, so that they end within a test
N_ENVS = 2
# [-] an episode's energies summed step by step in float64 against the env's float32 running sum
STEP_SUM_RTOL = 1e-5
# [-] a step's float32 reward terms summed in Python against the reward the step summed
REWARD_SUM_RTOL = 1e-5


def _short_env(**kwargs) -> ExcavatorEnv:
    env = ExcavatorEnv(**kwargs)
    p = env.params
    env.set_params(with_references(p, p.x_ref[:SHORT], p.v_ref[:SHORT]))
    return env


@pytest.fixture(scope="module")
def short_vec():
    """Two envs on episodes of SHORT steps with step infos: one compiled batch for the tests."""
    from excavator_env.envs.sb3 import ExcavatorVecEnv

    return ExcavatorVecEnv(env=_short_env(), num_envs=N_ENVS, step_infos=True)


def test_vec_monitor_records_each_episode_ledger(short_vec):
    """``VecMonitor(info_keywords=...)`` takes the ledger of every ended episode; with
    ``step_infos`` the steps' ledgers sum to it and their reward terms to the reward;
    ``evaluate_policy`` on it gives no missing-Monitor warning."""
    from stable_baselines3.common.vec_env import VecMonitor

    monitored = VecMonitor(short_vec, info_keywords=("ledger/input",))
    monitored.seed(3)
    monitored.reset()
    summed = np.zeros(N_ENVS)
    episodes = []
    for _ in range(SHORT):
        _, reward, done, infos = monitored.step(np.zeros((N_ENVS, 3), np.float32))
        for i, info in enumerate(infos):
            summed[i] += info["ledger_step"]["input"]
            terms = sum(info["reward_terms"].values())
            assert terms == pytest.approx(reward[i], rel=REWARD_SUM_RTOL)
        episodes += [info for info in infos if "episode" in info]
    assert done.all() and len(episodes) == N_ENVS
    for i, info in enumerate(episodes):
        assert info["episode"]["ledger/input"] == info["ledger/input"] > 0.0
        assert set(LEDGER_INFO_KEYS.values()) <= set(info)
        # the episode's ledger is its steps' (batched == single is tests/envs/test_envs.py's)
        assert summed[i] == pytest.approx(info["ledger/input"], rel=STEP_SUM_RTOL)
    from stable_baselines3.common.evaluation import evaluate_policy

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, lengths = evaluate_policy(_Zero(), monitored, N_ENVS, return_episode_rewards=True)
    assert lengths == [SHORT] * N_ENVS
    assert not [w for w in caught if "Monitor" in str(w.message)]


class _Zero:
    """A policy of zero actions with SB3's ``predict``."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 3), np.float32), None


@pytest.mark.parametrize("batched", [True, False], ids=["ExcavatorVecEnv", "DummyVecEnv"])
def test_make_vec_env_writes_the_monitor_csv_and_answers_as_dummy_vec_env(tmp_path, batched):
    """Through ``make_vec_env`` (rl-zoo3's path, each env factory wrapped in ``Monitor``) the
    episodes reach Monitor's CSV with their ledger columns, batched or over single envs;
    ``get_attr("spec")``, ``env_method("set_params")`` and ``env_is_wrapped`` answer the same on
    both, and ``evaluate_policy`` finds the episodes recorded (no missing-Monitor warning)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from excavator_env.envs.sb3 import ExcavatorVecEnv

    keys = ("ledger/input", "ledger/pav")
    vec = make_vec_env(
        ENV_ID, n_envs=N_ENVS, vec_env_cls=ExcavatorVecEnv if batched else DummyVecEnv, seed=0,
        monitor_dir=str(tmp_path), monitor_kwargs={"info_keywords": keys},
    )  # fmt: skip
    assert [s.id for s in vec.get_attr("spec")] == [ENV_ID] * N_ENVS
    assert vec.env_is_wrapped(Monitor) == [True] * N_ENVS
    assert vec.env_is_wrapped(VecNormalize) == [False] * N_ENVS
    base = vec.get_attr("params")[0]
    vec.env_method("set_params", with_references(base, base.x_ref[:SHORT], base.v_ref[:SHORT]))
    if batched:
        with pytest.raises(AttributeError, match=r"env_method\('reset'\).*set_params"):
            vec.env_method("reset")
        with pytest.raises(ValueError, match="every env"):
            vec.env_method("set_params", base, indices=[0])

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, lengths = evaluate_policy(_Zero(), vec, N_ENVS, return_episode_rewards=True)
    assert not [w for w in caught if "Monitor" in str(w.message)]
    assert lengths == [SHORT] * N_ENVS
    rows = []
    for path in sorted(tmp_path.glob("*.monitor.csv")):
        with open(path) as fh:
            rows += list(csv.DictReader(line for line in fh if not line.startswith("#")))
    assert len(rows) >= N_ENVS
    for row in rows:
        assert int(row["l"]) == SHORT and float(row["ledger/input"]) > float(row["ledger/pav"]) > 0


def test_ppo_trains_and_ledger_callback_logs_each_category(tmp_path, short_vec):
    """PPO through the VecEnv on episodes cut short, so that SB3's terminal path (the
    bootstrapped truncation, ``terminal_observation``, ``episode``) runs; with
    :class:`LedgerCallback` it writes ``ledger/<key>`` for every ledger key to SB3's logger (its
    CSV here; TensorBoard takes the same records)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure

    from excavator_env.envs.sb3 import LedgerCallback

    model = PPO("MlpPolicy", short_vec, n_steps=SHORT, batch_size=N_ENVS * SHORT, n_epochs=1,
                seed=0, device="cpu")  # fmt: skip
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(total_timesteps=3 * N_ENVS * SHORT, callback=LedgerCallback())
    assert model.num_timesteps >= 3 * N_ENVS * SHORT
    assert len(model.ep_info_buffer) >= 2 * N_ENVS  # episodes ended and were logged
    action, _ = model.predict(short_vec.reset(), deterministic=True)
    _, reward, _, infos = short_vec.step(action)
    assert np.all(np.isfinite(reward)) and len(infos) == N_ENVS
    with open(tmp_path / "progress.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows
    for key in LEDGER_KEYS:
        assert np.isfinite(float(rows[-1][f"ledger/{key}"])), key
    assert float(rows[-1]["ledger/input"]) > 0.0


def test_env_keywords_build_the_batch():
    """``ExcavatorVecEnv(num_envs=N, **ExcavatorEnv keywords)``: randomisation on, the envs'
    seeds give different episodes; keywords beside factories are refused."""
    from excavator_env.envs.sb3 import ExcavatorVecEnv

    vec = ExcavatorVecEnv(num_envs=N_ENVS, randomisation={"start_offset": 100})
    vec.seed(0)
    obs = vec.reset()
    assert not np.allclose(obs[0], obs[1])
    with pytest.raises(ValueError, match="randomisation"):
        ExcavatorVecEnv(env=ExcavatorEnv(), num_envs=2, randomisation={"start_offset": 1})
