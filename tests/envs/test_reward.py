"""The reward cannot be gamed: ending early never pays, the step-cost bound behind the terminal
penalty holds, the default energy part is the input, and the weights' rules hold.

Each configuration runs its episodes in one compiled, vmapped program (tracking weights x
policies, or both machines' random episodes). A circuit's degenerate strategies run in its widest
action mode: a narrower mode's action is one of the widest mode's (the command test below), so
its strategies are among them.
"""

import equinox as eqx
import jax
import numpy as np
import pytest
from jax import numpy as jnp

from excavator_env.envs.core import (
    CIRCUIT_MODES,
    ENERGY_KEYS,
    STEP_ENERGY_BOUND,
    Excavator,
    command,
    default_params,
    reward_weights,
    speed_fraction,
    with_references,
)
from excavator_env.envs.episode import run_episode
from excavator_env.params import MACHINES
from experiments.batch import stack

TRACKING_WEIGHTS = (0.0, 0.1, 1.0, 10.0)
OPERATOR = slice(28, 31)  # the operator's spool commands in the observation
WIDEST_MODES = {c: modes[-1] for c, modes in CIRCUIT_MODES.items()}  # every other mode within it
N_RANDOM = 32  # random episodes per machine and circuit for the bound
RANDOM_STEPS = 300  # [control steps] of each (6 s)
HOLD = 10  # control steps a random action is held
# [-] open centre's valves mode drives at the nominal speed; the widest mode's entry for it maps
# back through float32 (entry -> fraction -> speed), about an ulp off
NOMINAL_SPEED_RTOL = 1e-6
REWARD_SUM_RTOL = 1e-5  # float32 sum of ~12 terms against the reward
REWARD_SUM_ATOL = 1e-6  # [-] near-zero rewards: float32 rounding of terms of O(1)
INPUT_SPLIT_ATOL = 1e-3  # [J] float32 rounding of a step's ~40 J split into ten categories


def _following_pump_entry(env: Excavator, params) -> float:
    """The pump entry of following the cycle: full displacement (EH), the nominal drive speed
    (open centre), which is what open centre's ``valves`` mode drives at."""
    if env.circuit_name == "electro_hydraulic":
        return 1.0
    drive = params.machine.drive
    return float(2.0 * speed_fraction(drive, drive.speed_nominal) - 1.0)


def _policies(env: Excavator, params) -> dict[str, tuple[float, float]]:
    """Named constant strategies ``(pump entry, spool gain on the operator's command)`` in the
    circuit's widest mode; the pump entry is ignored in ``valves`` mode (load sensing)."""
    follow_pump = _following_pump_entry(env, params)
    policies = {
        "follow": (follow_pump, 1.0),
        "neutral spools": (follow_pump, 0.0),
        "reversed spools": (follow_pump, -1.0),
    }
    if env.circuit_name == "electro_hydraulic":
        policies["zero displacement"] = (-1.0, 1.0)
    elif env.action_mode != "valves":
        policies |= {"minimum speed": (-1.0, 1.0), "maximum speed": (1.0, 1.0)}
    return policies


def _action(env: Excavator, pump: jax.Array, gain: jax.Array, obs: jax.Array) -> jax.Array:
    spools = gain * obs[OPERATOR]
    if env.action_mode == "valves":
        return spools
    return jnp.concatenate([jnp.reshape(pump, (1,)), spools])


@pytest.fixture(scope="module", params=sorted(WIDEST_MODES))
def returns(request):
    """(policy, tracking weight) -> (return, terminated) on jcb_micro / jcmas_digging, in the
    circuit's widest action mode."""
    circuit = request.param
    mode = WIDEST_MODES[circuit]
    env = Excavator.make("jcb_micro", circuit, "jcmas_digging", mode)
    per_weight = [default_params(env, {"tracking": w}) for w in TRACKING_WEIGHTS]
    policies = _policies(env, per_weight[0])
    names = list(policies)
    grid = [(w, p) for w in range(len(TRACKING_WEIGHTS)) for p in names]
    params = jax.tree.map(lambda *x: jnp.stack(x), *[per_weight[w] for w, _ in grid])
    pump = jnp.asarray([policies[p][0] for _, p in grid])
    gain = jnp.asarray([policies[p][1] for _, p in grid])

    def episode(params, pump, gain):
        series = run_episode(
            env, params, jax.random.PRNGKey(0), lambda c, obs: (_action(env, pump, gain, obs), c),
            None,
        )  # fmt: skip
        terms = jnp.stack(list(series["reward_terms"].values()), axis=-1).sum(-1)
        return series["return"], jnp.any(series["terminated"]), series["reward"], terms

    ret, term, reward, terms = jax.jit(jax.vmap(episode))(params, pump, gain)
    np.testing.assert_allclose(terms, reward, rtol=REWARD_SUM_RTOL, atol=REWARD_SUM_ATOL)
    table = {
        (p, TRACKING_WEIGHTS[w]): (float(r), bool(t))
        for (w, p), r, t in zip(grid, np.asarray(ret), np.asarray(term), strict=True)
    }
    print(f"\njcb_micro {circuit} {mode}: return (terminated) per tracking weight")
    for p in names:
        cells = [f"{table[p, w][0]:12.1f}{'*' if table[p, w][1] else ' '}"
                 for w in TRACKING_WEIGHTS]  # fmt: skip
        print(f"  {p:18s}" + "".join(cells))
    return env, table


def test_no_degenerate_strategy_beats_following_the_cycle(returns):
    """Neutral and reversed spools and zero displacement score below following the operator
    at full displacement (EH) or the nominal drive speed (open centre), for every tracking
    weight; constant minimum and maximum drive speeds are printed, not asserted. These are the
    strategies of every action mode (a mode's action is one of the widest mode's: below)."""
    env, table = returns
    losers = [p for p in ("neutral spools", "reversed spools", "zero displacement")
              if (p, 0.0) in table]  # fmt: skip
    for w in TRACKING_WEIGHTS:
        follow, follow_terminated = table["follow", w]
        assert not follow_terminated, w
        for p in losers:
            assert table[p, w][0] < follow, (p, w, table[p, w][0], follow)
    expected = {"follow", "neutral spools", "reversed spools"} | {
        "open_centre": {"minimum speed", "maximum speed"},
        "electro_hydraulic": {"zero displacement"},
        "load_sensing": set(),
    }[env.circuit_name]
    assert set(table) == {(p, w) for p in expected for w in TRACKING_WEIGHTS}


@pytest.mark.parametrize(
    ("circuit", "mode"),
    [(c, m) for c, modes in CIRCUIT_MODES.items() for m in modes if m != WIDEST_MODES[c]],
)
def test_a_narrower_modes_action_commands_what_the_widest_modes_would(circuit, mode):
    """A ``pump`` action is the widest mode's with the operator's spools, a ``valves`` action
    (open centre) the widest mode's with the following pump entry: the plant gets the same
    command, so the degenerate strategies run in the widest mode cover every mode's."""
    narrow = Excavator.make("jcb_micro", circuit, "jcmas_digging", mode)
    widest = Excavator.make("jcb_micro", circuit, "jcmas_digging", WIDEST_MODES[circuit])
    params = narrow.default_params
    _, state = jax.jit(narrow.reset)(jax.random.PRNGKey(0), params)
    state = eqx.tree_at(lambda s: s.operator_spool, state, jnp.asarray([0.3, -0.7, 0.9]))
    actions = jax.random.uniform(jax.random.PRNGKey(2), (16, narrow.action_size), minval=-1.0)
    entry = jnp.asarray([_following_pump_entry(narrow, params)])
    for action in actions:
        if mode == "pump":
            embedded = jnp.concatenate([action, state.operator_spool])
        else:
            embedded = jnp.concatenate([entry, action])
        got, want = command(narrow, params, state, action), command(widest, params, state, embedded)
        assert got._fields == want._fields
        for field, a, b in zip(got._fields, got, want, strict=True):
            if field == "speed":
                np.testing.assert_allclose(a, b, rtol=NOMINAL_SPEED_RTOL, err_msg=field)
            else:
                np.testing.assert_array_equal(a, b, err_msg=field)


@pytest.mark.parametrize("circuit", sorted(CIRCUIT_MODES))
def test_step_cost_stays_below_the_bound_under_random_actions(circuit):
    """The terminal penalty rests on a bound of one step's cost: the sum of |E_k| stays below
    STEP_ENERGY_BOUND energy scales, and the cost of every step that does not terminate below
    ``step_cost_bound``, under random actions held 0.2 s with the pump entry at its top half of
    the time (the highest drive speed on open centre). Both machines in one program: a machine
    enters the env only as params data (experiments.batch.stack), one lane per machine and key
    (one vmap: nested over machines and keys, load sensing's program traced, lowered and
    compiled in 33 s instead of 20 s)."""
    mode = WIDEST_MODES[circuit]
    machines = sorted(MACHINES)
    env, *_ = envs = [Excavator.make(m, circuit, "jcmas_digging", mode) for m in machines]

    def cut(params):
        return with_references(params, params.x_ref[:RANDOM_STEPS], params.v_ref[:RANDOM_STEPS])

    per_machine = [cut(e.default_params) for e in envs]

    def episode(params, key):
        k_action, k_top = jax.random.split(key)
        actions = jax.random.uniform(k_action, (RANDOM_STEPS // HOLD, env.action_size), minval=-1.0)
        if mode != "valves":
            top = jax.random.bernoulli(k_top, 0.5)
            actions = actions.at[:, 0].set(jnp.where(top, 1.0, actions[:, 0]))
        actions = jnp.repeat(actions, HOLD, axis=0)
        series = run_episode(env, params, key, lambda k, obs: (actions[k], k + 1), 0)
        energy = sum(jnp.abs(series["ledger_step"][k]) for k in ENERGY_KEYS)
        taken = series["alive"] & ~series["terminated"]
        return (
            jnp.max(jnp.where(series["alive"], energy, 0.0)) / params.reward.energy_scale,
            jnp.max(jnp.where(taken, -series["reward"], -jnp.inf)),
        )

    keys = jax.random.split(jax.random.PRNGKey(1), N_RANDOM)
    lanes = stack([params for params in per_machine for _ in keys])
    energy, cost = jax.device_get(
        jax.jit(jax.vmap(episode))(lanes, jnp.tile(keys, (len(machines), 1)))
    )
    energy, cost = (x.reshape(len(machines), N_RANDOM) for x in (energy, cost))
    for k, (machine, params) in enumerate(zip(machines, per_machine, strict=True)):
        bound = float(params.reward.step_cost_bound)
        print(f"\n{machine} {circuit}: max sum|E_k| {energy[k].max():.2f} scales, "
              f"max step cost {cost[k].max():.2f} of {bound:.2f}")  # fmt: skip
        assert energy[k].max() < STEP_ENERGY_BOUND, machine
        assert cost[k].max() < bound, machine


def test_the_default_energy_part_is_the_input_split_by_category():
    env = Excavator.make("jcb_micro", "open_centre", "jcmas_digging", "valves")
    params = env.default_params
    series = run_episode(env, params, jax.random.PRNGKey(0),
                         lambda c, obs: (obs[OPERATOR], c), None)  # fmt: skip
    terms, steps = series["reward_terms"], series["ledger_step"]
    energy = sum(terms[f"energy_{k}"] for k in ENERGY_KEYS)
    np.testing.assert_allclose(
        -energy * params.reward.energy_scale,
        steps["input"],
        rtol=REWARD_SUM_RTOL,
        atol=INPUT_SPLIT_ATOL,
    )
    assert float(jnp.sum(terms["energy_actuator_work"])) != 0.0  # lifting is charged


def test_weight_rules_are_errors_that_name_the_key():
    weights, _ = reward_weights({"weights": {"input": 2.0, "pav": 0.5}})
    assert weights["pav"] == 0.5 and weights["residual"] == 2.0 and weights["valves"] == 2.0
    with pytest.raises(ValueError, match=r"reward\.weights\.actuator_work"):
        reward_weights({"weights": {"input": 1.0, "actuator_work": 1.5}})
    with pytest.raises(ValueError, match=r"reward\.weights\.fluid_stored"):
        reward_weights({"weights": {"input": 0.0, "fluid_stored": 0.1}})
    with pytest.raises(ValueError, match=r"reward\.weights\.pump"):
        reward_weights({"weights": {"pump": -1.0}})
    with pytest.raises(ValueError, match=r"reward\.weights\.residual"):
        reward_weights({"weights": {"residual": 1.0}})
    zeros = dict.fromkeys((k for k in ENERGY_KEYS if k != "residual"), 0.0)
    with pytest.raises(ValueError, match="constant"):
        reward_weights({"weights": {"input": 0.0, **zeros}, "tracking": 0.0})
