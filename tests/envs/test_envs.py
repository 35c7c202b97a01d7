"""The four shells over the functional core: ecosystem checkers, batched == looped, seeding,
autoreset, bad actions, reward terms, and PPO training through the SB3 VecEnv.

stable-baselines3 (and with it torch) is imported inside the tests that need it, so that the
rest of the suite runs without torch loaded.
"""

import pickle
import warnings

import equinox as eqx
import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.vector import AutoresetMode

import excavator_env  # noqa: F401  (registers the env id)
from excavator_env.envs import ENV_ID
from excavator_env.envs.core import CIRCUIT_MODES, OBS_OPERATOR_SPOOL, with_references
from excavator_env.envs.gym_env import ExcavatorEnv, ExcavatorVectorEnv
from excavator_env.params import MACHINES

# [-] of O(1) observations: the vmapped and the single compiled steps round differently in
# float32 (one step: ~1e-6; over many steps the swash plate's stick-slip switch can amplify it)
FLOAT32_ATOL = 1e-5
# [-] the same over a trajectory: the per-step differences add up over an episode's steps
# (measured 1.01e-5 after 24 steps on jcb_micro's open centre); a wrong reset or a wrong start
# offset moves the observations by O(0.1), so this still tells the bookkeeping apart
TRAJECTORY_ATOL = 1e-4
# two float32 ulps of the longest cylinder's pin-to-pin length: a stroke is that length less a
# constant, and the batched and the single programs' trig round it apart (measured 0.6 ulp)
LENGTH_ROUNDING_ULPS = 2
SEEDED_STEPS = 5  # steps compared between vector env i and a single env seeded s + i
REWARD_SUM_RTOL = 1e-6  # float32 sum of the terms against the reward summed in float32
SHORT = 12  # [control steps] episodes cut to this in the autoreset tests
N_ENVS = 4
# The checkers test the API: the spaces and dtypes come from the action mode alone, the step's
# returns from the circuit, and a machine enters only as params data. So they run the default
# env, then every other circuit's modes, the machines in turn: every circuit and every mode
# once. The open centre's pump modes (the pump entry commanding the drive speed) run their
# episodes in tests/envs/test_reward.py, in pump_valves, whose actions hold every narrower mode's
# (the command test there).
_OTHER_CIRCUITS = [
    (c, m) for c, modes in CIRCUIT_MODES.items() if c != "open_centre" for m in modes
]  # fmt: skip
CASES = [("jcb_micro", "open_centre", "valves")] + [
    (list(MACHINES)[(i + 1) % len(MACHINES)], circuit, mode)
    for i, (circuit, mode) in enumerate(_OTHER_CIRCUITS)
]
assert {mode for _, _, mode in CASES} == {m for modes in CIRCUIT_MODES.values() for m in modes}


def _short(params, steps: int = SHORT):
    """Params whose cycle ends after ``steps`` control steps (truncation comes from them)."""
    return with_references(params, params.x_ref[:steps], params.v_ref[:steps])


def _operator_atol(params) -> float:
    """[-] the operator's suggested spools (observed) near zero stroke error, where an episode
    starts: the law's steepest slope, gain x (1 + overlap / width) [1/m]
    (controllers/operator.py), times the strokes' float32 rounding
    (:data:`LENGTH_ROUNDING_ULPS`)."""
    op, lk = params.operator, params.machine.linkage
    slope = np.max(np.asarray(op.gain) * (1.0 + np.asarray(op.deadband) / op.deadband_width))
    longest = np.max(np.asarray(lk.cylinder_min_length) + np.asarray(lk.cylinder_stroke))
    return float(slope * LENGTH_ROUNDING_ULPS * np.spacing(np.float32(longest)))


def _assert_observations_agree(batched, single, params) -> None:
    """Every observation within :data:`FLOAT32_ATOL`, the operator's spools within the rounding
    its law amplifies (:func:`_operator_atol`; about 4e-5 on jcb_micro's open centre)."""
    operator = np.zeros(batched.shape[-1], bool)
    operator[OBS_OPERATOR_SPOOL] = True
    np.testing.assert_allclose(batched[..., ~operator], single[..., ~operator], atol=FLOAT32_ATOL)
    np.testing.assert_allclose(batched[..., operator], single[..., operator],
                               atol=_operator_atol(params))  # fmt: skip


def _random_actions(rng, shape, n):
    return rng.uniform(-1.0, 1.0, size=(n, *shape)).astype(np.float32)


@pytest.mark.parametrize(("machine", "circuit", "action_mode"), CASES)
def test_gymnasium_and_sb3_checkers_pass(machine, circuit, action_mode):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(ENV_ID, machine=machine, circuit=circuit, action_mode=action_mode)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checker's warning is a failure here
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)


def test_params_whose_cycle_length_disagrees_with_the_references_are_refused():
    env = gym.make("excavator_env/Excavator-v0").unwrapped
    params = env.params
    too_long = eqx.tree_at(lambda p: p.cycle_steps, params, jnp.asarray(10_000, jnp.int32))
    with pytest.raises(ValueError, match=r"cycle_steps: 10000 must be in \[1, 788\]"):
        env.set_params(too_long)
    cut = params.x_ref[:100], params.v_ref[:100]
    with pytest.raises(ValueError, match="cycle_steps: 788 must be in"):  # refs cut, not the length
        env.set_params(eqx.tree_at(lambda p: (p.x_ref, p.v_ref), params, cut))
    env.set_params(with_references(params, *cut))
    assert int(env.params.cycle_steps) == 100


def test_references_of_another_cycle_without_its_first_pose_are_refused():
    """The episode starts at ``theta_guess``'s pose: levelling's references on digging's start
    would open with a step of a large share of the stroke, so they are refused by name."""
    env = gym.make(ENV_ID).unwrapped
    levelling = gym.make(ENV_ID, cycle="jcmas_levelling").unwrapped.params
    with pytest.raises(ValueError, match="theta_guess: its pose is"):
        env.set_params(with_references(env.params, levelling.x_ref, levelling.v_ref))
    env.set_params(levelling)  # the cycle's references with its own first pose
    assert int(env.params.cycle_steps) == int(levelling.cycle_steps)


def test_a_mode_a_circuit_cannot_take_is_refused():
    with pytest.raises(ValueError, match="action_mode"):
        ExcavatorEnv(circuit="load_sensing", action_mode="pump")
    with pytest.raises(ValueError, match="action_mode"):
        ExcavatorEnv(circuit="electro_hydraulic", action_mode="valves")
    with pytest.raises(ValueError, match="cycle"):
        ExcavatorEnv(cycle="casoli_table3")


@pytest.fixture(scope="module")
def vector_and_singles():
    """A NEXT_STEP vector env and N_ENVS single envs, 30 random steps from seed 7.

    Open centre with its drive-speed pump entry: an EH pump starts at standby, where its swash
    plate sticks and slips, and the batched and single programs round differently enough to
    flip a Karnopp stick decision (2e-4 of the swash fraction within 5 steps, measured), which no
    float tolerance covers."""
    vec = ExcavatorVectorEnv(N_ENVS, circuit="open_centre", action_mode="pump_valves")
    singles = [ExcavatorEnv(circuit="open_centre", action_mode="pump_valves")
               for _ in range(N_ENVS)]  # fmt: skip
    actions = _random_actions(np.random.default_rng(0), vec.action_space.shape, 30)
    return vec, singles, actions


def _run_vector(vec, actions, seed):
    obs, _ = vec.reset(seed=seed)
    out = [obs]
    for a in actions:
        out.append(vec.step(a)[0])
    return np.stack(out)


def test_batched_step_equals_looped_single_steps(vector_and_singles):
    vec, _, actions = vector_and_singles
    _run_vector(vec, actions, seed=7)  # states well into the cycle
    _, states, _ = vec._carry
    core, params = vec.core, vec.params
    batched = jax.vmap(lambda s, a: core.step(None, s, a, params)[0])(states, actions[0])
    single = jax.jit(lambda s, a: core.step(None, s, a, params)[0])
    for i in range(N_ENVS):
        state_i = jax.tree.map(lambda x, i=i: x[i], states)
        np.testing.assert_allclose(batched[i], single(state_i, actions[0][i]), atol=FLOAT32_ATOL)


def test_vector_env_i_runs_as_a_single_env_seeded_s_plus_i(vector_and_singles):
    vec, singles, actions = vector_and_singles
    batched = _run_vector(vec, actions[:SEEDED_STEPS], seed=7)
    for i, env in enumerate(singles):
        obs, _ = env.reset(seed=7 + i)
        looped = [obs] + [env.step(a[i])[0] for a in actions[:SEEDED_STEPS]]
        np.testing.assert_allclose(batched[:, i], np.stack(looped), atol=FLOAT32_ATOL)


def test_same_seed_gives_bit_identical_episodes(vector_and_singles):
    vec, singles, actions = vector_and_singles
    np.testing.assert_array_equal(_run_vector(vec, actions, 3), _run_vector(vec, actions, 3))
    env = singles[0]
    runs = []
    for _ in range(2):
        env.reset(seed=11)
        runs.append(np.stack([env.step(a[0])[0] for a in actions]))
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_autoreset_returns_the_right_final_observation(mode):
    single = ExcavatorEnv()
    vec = ExcavatorVectorEnv(2, autoreset_mode=mode, params=_short(single.params))
    single.set_params(_short(single.params))
    actions = np.zeros((SHORT + 2, 2, 3), np.float32)
    vec.reset(seed=5)
    single.reset(seed=5)
    for _ in range(SHORT):
        last = single.step(actions[0, 0])[0]
    for k in range(SHORT):
        obs, _, terminated, truncated, info = vec.step(actions[k])
    assert truncated.all() and not terminated.any()
    if mode == AutoresetMode.SAME_STEP:
        # the last observation is in info; the returned one starts the next episode (phase 0)
        np.testing.assert_allclose(info["final_obs"][0], last, atol=FLOAT32_ATOL)
        assert info["_final_obs"].all()
        assert obs[0][-1] == 0.0
    else:
        # the last observation is returned; the next step resets, ignores the action, pays 0
        np.testing.assert_allclose(obs[0], last, atol=FLOAT32_ATOL)
        obs, reward, terminated, truncated, _ = vec.step(actions[SHORT])
        assert obs[0][-1] == 0.0 and (reward == 0.0).all()
        assert not (terminated | truncated).any()


def test_envs_reset_alone_or_together_run_the_episodes_of_single_envs():
    """With 4 envs (1 reset slot) and per-env params, envs 0 and 1 start every episode at the
    cycle's beginning and end together; envs 2 and 3 start at random offsets and end alone. Each
    env runs the episodes of a single env that resets itself (no seed) when one ends."""
    n_envs, steps = 4, 60
    base = _short(ExcavatorEnv().params, 2 * SHORT)
    offsets = (0, 0, SHORT, SHORT)
    per_env = [eqx.tree_at(lambda p: p.randomisation.start_offset, base, k) for k in offsets]
    vec = ExcavatorVectorEnv(n_envs, params=jax.tree.map(lambda *x: np.stack(x), *per_env))
    singles = [ExcavatorEnv() for _ in range(n_envs)]
    actions = _random_actions(np.random.default_rng(3), vec.action_space.shape, steps)
    obs, _ = vec.reset(seed=21)
    looped = []
    for i, env in enumerate(singles):
        env.set_params(per_env[i])
        looped.append(env.reset(seed=21 + i)[0])
    _assert_observations_agree(obs, np.stack(looped), base)
    ended, resets_per_step = np.zeros(n_envs, bool), []
    for a in actions:
        obs, _, terminated, truncated, _ = vec.step(a)
        resets_per_step.append(int(ended.sum()))
        for i, env in enumerate(singles):
            looped[i] = env.reset()[0] if ended[i] else env.step(a[i])[0]
        np.testing.assert_allclose(obs, np.stack(looped), atol=TRAJECTORY_ATOL)
        ended = terminated | truncated
    assert 1 in resets_per_step and max(resets_per_step) >= 2, resets_per_step


def test_nan_or_inf_actions_name_the_entry():
    from excavator_env.envs.sb3 import ExcavatorVecEnv

    env = ExcavatorEnv(action_mode="pump_valves")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action\[2\] \(arm\) is nan"):
        env.step(np.array([0.0, 0.0, np.nan, 0.0], np.float32))
    with pytest.raises(ValueError, match=r"shape"):
        env.step(np.zeros(3, np.float32))
    vec = ExcavatorVecEnv(env=ExcavatorEnv(), num_envs=2)
    vec.reset()
    with pytest.raises(ValueError, match=r"action\[1, 0\] \(boom\) is inf"):
        vec.step(np.array([[0, 0, 0], [np.inf, 0, 0]], np.float32))


def test_out_of_range_actions_are_clipped():
    env = ExcavatorEnv()
    results = []
    for scale in (1.0, 7.0):
        env.reset(seed=2)
        results.append([env.step(np.array([scale, -scale, 0.5], np.float32))[0]
                        for _ in range(5)])  # fmt: skip
    np.testing.assert_array_equal(np.stack(results[0]), np.stack(results[1]))


def test_reward_terms_sum_to_the_reward_and_info_has_the_ledger():
    env = ExcavatorEnv(reward={"weights": {"input": 0.5}, "tracking": 2.0})
    env.reset(seed=0)
    for _ in range(10):
        _, reward, _, _, info = env.step(env.action_space.sample())
        terms = info["reward_terms"]
        assert sum(terms.values()) == pytest.approx(reward, rel=REWARD_SUM_RTOL)
        assert terms["energy_valves"] <= 0.0 and terms["energy_pav"] <= 0.0
        assert terms["terminal"] == 0.0 and "energy_input" not in terms  # input is split
        assert set(info) == {"ledger_step", "ledger", "reward_terms", "residual"}
    assert info["ledger"]["input"] > info["ledger_step"]["input"] > 0.0
    with pytest.raises(ValueError, match=r"reward\.weights\.nope"):
        ExcavatorEnv(reward={"weights": {"nope": 1.0}})


def test_render_draws_an_image():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert image.std() > 0.0  # not a blank canvas


def test_make_vec_entry_point_and_per_env_params():
    env = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(env.unwrapped, ExcavatorVectorEnv)
    assert env.unwrapped.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    base = env.unwrapped.params
    hot = eqx.tree_at(
        lambda p: p.machine.fluid.temperature, base, base.machine.fluid.temperature + 20.0
    )
    stacked = jax.tree.map(lambda a, b: np.stack([np.asarray(a), np.asarray(b)]), base, hot)
    vec = ExcavatorVectorEnv(2, params=stacked)
    vec.reset(seed=0)
    obs, *_ = vec.step(np.full((2, 3), 0.5, np.float32))
    assert not np.allclose(obs[0], obs[1])  # thinner oil, other pressures


def test_single_env_set_params_keeps_its_compiled_step():
    """Params of the same layout (per-episode randomisation) reuse the single env's compiled
    step: set_params never recompiles (issue 15 item 4)."""
    env = ExcavatorEnv()
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))
    step = env._functions.step
    compiled = step._cache_size()
    env.set_params(eqx.tree_at(lambda p: p.randomisation.payload_max, env.params, 10.0))
    env.reset(seed=1)
    env.step(np.zeros(3, np.float32))
    assert env._functions.step is step and step._cache_size() == compiled
    assert 0.0 <= float(env.state.payload) <= 10.0


def test_a_pickled_single_env_steps_on_as_the_original():
    """SubprocVecEnv and copies pickle the env mid-episode; its compiled step is rebuilt."""
    env = ExcavatorEnv()
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))
    copy = pickle.loads(pickle.dumps(env))
    action = np.full(3, 0.5, np.float32)
    np.testing.assert_array_equal(copy.step(action)[0], env.step(action)[0])


RANDOMISED = {"start_offset": 50, "start_noise": 0.01, "payload_max": 20.0,
              "temperature_range": 10.0}  # fmt: skip


def test_episode_randomness_is_a_keyword_and_comes_from_the_seed():
    """``randomisation=`` through ``gym.make`` and ``make_vec``: seeds then change episodes,
    the same seed gives the same one; off (the default), every seed gives the same episode."""
    env = gym.make(ENV_ID, randomisation=RANDOMISED)
    first = [env.reset(seed=s)[0] for s in (1, 2)]
    np.testing.assert_array_equal(first[0], env.reset(seed=1)[0])
    assert not np.allclose(first[0], first[1])
    state = env.unwrapped.state
    assert 0 < state.payload < 20.0 and 0 <= int(state.step) <= 50
    plain = gym.make(ENV_ID)
    np.testing.assert_array_equal(plain.reset(seed=1)[0], plain.reset(seed=2)[0])
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                       randomisation=RANDOMISED)  # fmt: skip
    obs, _ = vec.reset(seed=1)
    # env i runs seed + i's episodes, batched (float32 rounding apart)
    _assert_observations_agree(obs, np.stack(first), env.unwrapped.params)


@pytest.mark.parametrize(
    ("entry", "match"),
    [
        ({"start_noise": 0.5}, r"randomisation\.start_noise: 0\.5 is outside \[0\.0, 0\.1\]"),
        ({"start_offset": 2.5}, r"randomisation\.start_offset: an integer"),
        ({"start_offset": 10_000}, r"randomisation\.start_offset: 10000 is outside \[0, 787\]"),
        ({"payload_max": float("nan")}, r"randomisation\.payload_max"),
        ({"temperature_range": -1.0}, r"randomisation\.temperature_range"),
        ({"noise": 0.1}, r"randomisation: unknown keys \['noise'\]"),
    ],
)
def test_a_bad_randomisation_names_its_key_and_range(entry, match):
    with pytest.raises(ValueError, match=match):
        ExcavatorEnv(randomisation=entry)


def test_autoreset_mode_takes_the_enum_its_value_and_its_name():
    from excavator_env.envs.gym_env import autoreset_mode_of

    for spelling in (AutoresetMode.SAME_STEP, "SameStep", "SAME_STEP"):
        assert autoreset_mode_of(spelling) == AutoresetMode.SAME_STEP
    assert autoreset_mode_of("NEXT_STEP") == AutoresetMode.NEXT_STEP
    vec = ExcavatorVectorEnv(1, autoreset_mode="SAME_STEP")
    assert vec.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    with pytest.raises(ValueError, match=r"autoreset_mode: 'DISABLED'; supported: 'NEXT_STEP'"):
        ExcavatorVectorEnv(1, autoreset_mode="DISABLED")
