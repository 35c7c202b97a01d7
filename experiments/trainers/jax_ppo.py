"""PPO written for the functional core: the whole training step compiled.

One evaluation period, ``iterations`` x (a rollout of ``n_steps`` over the batched envs with
their resets fused in, GAE, ``n_epochs`` x ``n_minibatches`` clipped-surrogate updates), is one
jitted function (a ``lax.scan`` over iterations); the host loop (:mod:`experiments.train`) logs,
evaluates and checkpoints between periods. Every array of the agent, optimiser and observation
normaliser has a leading seed axis, so ``S`` seeds train in one program; their envs run as one
flat batch of ``S x num_envs`` (a vmap over seeds would turn the reset's branch into a select
that resets every env every step). Networks in equinox, the optimiser in optax; a Gaussian policy
with a state-independent log std, its samples clipped by the env as any action is. Observations
are standardised inside the loop with running statistics updated after each iteration, so a
rollout and the update on it see the same normalisation. Same config and seed, same bits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import equinox as eqx
import jax
import optax
from jax import Array
from jax import numpy as jnp

from controllers import policy
from excavator_env.envs.core import OBS_CYCLE_PHASE, OBS_SIZE, EnvParams, Excavator
from excavator_env.envs.vector import autoreset_functions

LOG_2PI_E = math.log(2.0 * math.pi * math.e)
ADV_EPSILON = 1e-8  # [-] added to the advantages' std when standardising a minibatch
ADAM_EPSILON = 1e-5  # [-] as SB3's and CleanRL's PPO
PRIOR_COUNT = 1e-4  # [-] weight of the normaliser's prior (mean 0, var 1), as SB3's RunningMeanStd


@dataclass(frozen=True)
class PPOSettings:
    """Hyperparameters (the config's ``algorithm`` section) and the batch size."""

    num_envs: int = 1024
    n_steps: int = 32  # [control steps] per env per iteration
    n_epochs: int = 4
    n_minibatches: int = 8
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    hidden: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    log_std_init: float = -0.5
    reward_scale: float = 0.1  # [-] rewards are multiplied by this for the value targets
    obs_clip: float = 10.0  # [-] standardised observations clipped to +-this
    obs_epsilon: float = 1e-8  # [-] added to the running variance
    # False: the actor never sees the cycle's phase (its input there is zero, and the shipped
    # policy's weights from it are zero); the critic keeps it, as a return depends on the time
    # left. A policy tied to the phase learns one cycle's timing instead of its pressures.
    actor_sees_phase: bool = True

    @property
    def steps_per_iteration(self) -> int:
        return self.num_envs * self.n_steps


class ActorCritic(eqx.Module):
    """Separate actor and critic MLPs and the policy's log std."""

    actor: tuple[eqx.nn.Linear, ...]
    critic: tuple[eqx.nn.Linear, ...]
    log_std: Array  # (action_size,)
    activation: str = eqx.field(static=True)
    actor_blind: tuple[int, ...] = eqx.field(static=True, default=())  # observation entries


def _mlp(key: Array, sizes: list[int], gains: list[float]) -> tuple[eqx.nn.Linear, ...]:
    """Linear layers with orthogonal weights (gain per layer) and zero biases."""
    layers = []
    for i, k in enumerate(jax.random.split(key, len(sizes) - 1)):
        layer = eqx.nn.Linear(sizes[i], sizes[i + 1], key=k)
        weight = jax.nn.initializers.orthogonal(gains[i])(k, (sizes[i + 1], sizes[i]))
        layers.append(eqx.tree_at(lambda m: (m.weight, m.bias), layer,
                                  (weight, jnp.zeros(sizes[i + 1]))))  # fmt: skip
    return tuple(layers)


def make_agent(key: Array, obs_size: int, action_size: int, s: PPOSettings) -> ActorCritic:
    """The initial agent: hidden gains sqrt(2), 0.01 on the policy head, 1 on the value head."""
    k_actor, k_critic = jax.random.split(key)
    hidden = [math.sqrt(2.0)] * len(s.hidden)
    return ActorCritic(
        actor=_mlp(k_actor, [obs_size, *s.hidden, action_size], [*hidden, 0.01]),
        critic=_mlp(k_critic, [obs_size, *s.hidden, 1], [*hidden, 1.0]),
        log_std=jnp.full(action_size, s.log_std_init, jnp.float32),
        activation=s.activation,
        actor_blind=() if s.actor_sees_phase else (OBS_CYCLE_PHASE,),
    )


def _forward(layers: tuple[eqx.nn.Linear, ...], activation: str, x: Array) -> Array:
    for layer in layers[:-1]:
        x = policy.ACTIVATIONS[activation](x @ layer.weight.T + layer.bias)
    return x @ layers[-1].weight.T + layers[-1].bias


def _apply(agent: ActorCritic, obs: Array) -> tuple[Array, Array]:
    """Action means (..., action_size) and values (...) of standardised observations; the
    actor's input is zero at its blind entries."""
    seen = obs.at[..., jnp.asarray(agent.actor_blind)].set(0.0) if agent.actor_blind else obs
    mean = _forward(agent.actor, agent.activation, seen)
    return mean, _forward(agent.critic, agent.activation, obs)[..., 0]


def _log_prob(agent: ActorCritic, mean: Array, action: Array) -> Array:
    z = (action - mean) * jnp.exp(-agent.log_std)
    return jnp.sum(-0.5 * z**2 - agent.log_std - 0.5 * math.log(2.0 * math.pi), axis=-1)


class ObsStats(NamedTuple):
    """Running mean and variance of the observations (parallel Welford update)."""

    mean: Array
    var: Array
    count: Array


def _stats_update(stats: ObsStats, batch: Array) -> ObsStats:
    flat = batch.reshape(-1, batch.shape[-1])
    n = flat.shape[0]
    mean, var = jnp.mean(flat, axis=0), jnp.var(flat, axis=0)
    total = stats.count + n
    delta = mean - stats.mean
    new_mean = stats.mean + delta * n / total
    m2 = stats.var * stats.count + var * n + delta**2 * stats.count * n / total
    return ObsStats(new_mean, m2 / total, total)


def _standardise(s: PPOSettings, stats: ObsStats, obs: Array) -> Array:
    return jnp.clip((obs - stats.mean) / jnp.sqrt(stats.var + s.obs_epsilon),
                    -s.obs_clip, s.obs_clip)  # fmt: skip


def policy_params(s: PPOSettings, agent: ActorCritic, stats: ObsStats) -> policy.PolicyParams:
    """The deterministic controller of one seed's agent (no seed axis): the actor's mean,
    clipped as the env clips; the weights from its blind entries zero, which is the same
    function as zeroing those inputs."""
    weights = [layer.weight.T for layer in agent.actor]
    if agent.actor_blind:
        weights[0] = weights[0].at[jnp.asarray(agent.actor_blind)].set(0.0)
    return policy.PolicyParams(
        weights=tuple(weights),
        biases=tuple(layer.bias for layer in agent.actor),
        obs_mean=stats.mean, obs_var=stats.var, activation=s.activation, output="clip",
        obs_clip=s.obs_clip, obs_epsilon=s.obs_epsilon,
    )  # fmt: skip


class TrainState(NamedTuple):
    """Everything the training carries between iterations; leading axis: seeds (``S``), or
    ``S x num_envs`` for the envs."""

    agent: ActorCritic
    opt_state: Any
    stats: ObsStats
    env: Any  # the autoreset carry
    obs: Array  # (S num_envs, obs_size) raw observations
    episode_return: Array  # (S num_envs,) undiscounted return of each env's running episode
    key: Array  # (S, 2)
    iteration: Array  # () iterations done


class Trainer(NamedTuple):
    """``init(seeds) -> TrainState`` and the compiled ``period(state) -> (state, metrics)``,
    metrics (iterations, S) per key."""

    init: Any
    period: Any
    settings: PPOSettings


def _optimiser(s: PPOSettings) -> optax.GradientTransformation:
    return optax.chain(optax.clip_by_global_norm(s.max_grad_norm),
                       optax.adam(s.learning_rate, eps=ADAM_EPSILON))  # fmt: skip


def make_trainer(
    core: Excavator,
    params: EnvParams,
    s: PPOSettings,
    n_seeds: int,
    iterations: int,
    params_axes: Any = None,
) -> Trainer:
    """PPO on ``core`` with ``params``, ``n_seeds`` seeds, ``iterations`` iterations per
    compiled period. ``params`` are shared by every env, or, with ``params_axes`` (vmap axes,
    :func:`excavator_env.envs.motions.reference_axes`), some of their leaves carry a leading
    axis of ``n_seeds x num_envs``: one entry per env."""
    n_envs, n_all = s.num_envs, n_seeds * s.num_envs
    if (s.n_steps * n_envs) % s.n_minibatches:
        raise ValueError(f"algorithm.n_minibatches: {s.n_minibatches} does not divide "
                         f"n_steps x num_envs = {s.n_steps * n_envs}")  # fmt: skip
    envs = autoreset_functions(core, n_all, same_step=True, per_env=params_axes)
    optimiser = _optimiser(s)

    def per_seed(x: Array) -> Array:
        return x.reshape(n_seeds, n_envs, *x.shape[1:])

    def init(seeds: Array) -> TrainState:
        keys = jax.vmap(jax.random.PRNGKey)(seeds)
        split = jax.vmap(lambda k: jax.random.split(k, 3))(keys)
        # One agent per seed, stacked: a vmapped init runs batched QRs concurrently, which
        # deadlocks jaxlib's CPU thread pool when it has as few threads as this 2-core machine.
        agents = [make_agent(k, OBS_SIZE, core.action_size, s) for k in split[:, 0]]
        agent = jax.tree.map(lambda *leaves: jnp.stack(leaves), *agents)
        chains = jax.vmap(lambda k: jax.random.split(k, n_envs))(split[:, 1]).reshape(n_all, 2)
        obs, env = envs.reset(chains, params)
        stats = ObsStats(jnp.zeros((n_seeds, OBS_SIZE)), jnp.ones((n_seeds, OBS_SIZE)),
                         jnp.full((n_seeds,), PRIOR_COUNT))  # fmt: skip
        stats = jax.vmap(_stats_update)(stats, per_seed(obs))
        return TrainState(
            agent=agent, opt_state=jax.vmap(optimiser.init)(agent), stats=stats, env=env,
            obs=obs, episode_return=jnp.zeros(n_all), key=split[:, 2],
            iteration=jnp.zeros((), jnp.int32),
        )  # fmt: skip

    def rollout_step(carry, _):
        agent, stats, env, obs, ep_ret, key = carry
        key, k_noise = jax.vmap(lambda k: tuple(jax.random.split(k)))(key)
        raw = per_seed(obs)
        obs_n = jax.vmap(lambda st, o: _standardise(s, st, o))(stats, raw)
        mean, value = jax.vmap(_apply)(agent, obs_n)
        noise = jax.vmap(lambda k: jax.random.normal(k, (n_envs, core.action_size)))(k_noise)
        action = mean + jnp.exp(agent.log_std)[:, None, :] * noise
        log_prob = jax.vmap(_log_prob)(agent, mean, action)
        obs, env, reward, terminated, truncated, info = envs.step(
            env, action.reshape(n_all, -1), params
        )
        final = jax.vmap(lambda st, o: _standardise(s, st, o))(stats, per_seed(info["final_obs"]))
        next_value = jax.vmap(_apply)(agent, final)[1]
        done = terminated | truncated
        ep_ret = ep_ret + reward
        finished = jnp.where(done, ep_ret, 0.0)
        ep_ret = jnp.where(done, 0.0, ep_ret)
        transition = {
            "obs": obs_n, "raw_obs": raw, "action": action,
            "log_prob": log_prob, "value": value, "next_value": next_value,
            "reward": per_seed(reward) * s.reward_scale, "terminated": per_seed(terminated),
            "done": per_seed(done), "finished": per_seed(finished),
        }  # fmt: skip
        return (agent, stats, env, obs, ep_ret, key), transition

    def advantages(t):
        """GAE over time (T, S, N); a truncated step bootstraps from its final observation."""

        def back(next_adv, x):
            delta = x["reward"] + s.gamma * x["next_value"] * (1.0 - x["terminated"]) - x["value"]
            adv = delta + s.gamma * s.gae_lambda * (1.0 - x["done"]) * next_adv
            return adv, adv

        keys = ("reward", "next_value", "terminated", "value", "done")
        inputs = {k: t[k].astype(jnp.float32) for k in keys}
        _, adv = jax.lax.scan(back, jnp.zeros_like(t["value"][0]), inputs, reverse=True)
        return adv, adv + t["value"]

    def loss_fn(agent, mb):
        mean, value = _apply(agent, mb["obs"])
        ratio = jnp.exp(_log_prob(agent, mean, mb["action"]) - mb["log_prob"])
        adv = (mb["adv"] - jnp.mean(mb["adv"])) / (jnp.std(mb["adv"]) + ADV_EPSILON)
        clipped = jnp.clip(ratio, 1.0 - s.clip_range, 1.0 + s.clip_range)
        pg = -jnp.mean(jnp.minimum(ratio * adv, clipped * adv))
        v_loss = 0.5 * jnp.mean((value - mb["ret"]) ** 2)
        entropy = jnp.sum(agent.log_std + 0.5 * LOG_2PI_E)
        total = pg + s.vf_coef * v_loss - s.ent_coef * entropy
        stats = {
            "policy_loss": pg, "value_loss": v_loss, "entropy": entropy,
            "approx_kl": jnp.mean((ratio - 1.0) - jnp.log(ratio)),
            "clip_fraction": jnp.mean(jnp.abs(ratio - 1.0) > s.clip_range),
        }  # fmt: skip
        return total, stats

    def update_one_seed(agent, opt_state, data, key):
        """Epochs of minibatch updates for one seed; ``data`` leaves (T, N, ...)."""
        flat = jax.tree.map(lambda x: x.reshape(-1, *x.shape[2:]), data)
        size = flat["obs"].shape[0]

        def epoch(carry, k):
            agent, opt_state = carry
            order = jax.random.permutation(k, size).reshape(s.n_minibatches, -1)

            def minibatch(carry, idx):
                agent, opt_state = carry
                mb = jax.tree.map(lambda x: x[idx], flat)
                grads, stats = jax.grad(loss_fn, has_aux=True)(agent, mb)
                updates, opt_state = optimiser.update(grads, opt_state, agent)
                return (optax.apply_updates(agent, updates), opt_state), stats

            return jax.lax.scan(minibatch, (agent, opt_state), order)

        (agent, opt_state), stats = jax.lax.scan(
            epoch, (agent, opt_state), jax.random.split(key, s.n_epochs)
        )
        return agent, opt_state, jax.tree.map(jnp.mean, stats)

    def iteration(state: TrainState, _):
        carry0 = (state.agent, state.stats, state.env, state.obs, state.episode_return,
                  state.key)  # fmt: skip
        carry, t = jax.lax.scan(rollout_step, carry0, None, length=s.n_steps)
        _, _, env, obs, ep_ret, key = carry
        adv, ret = advantages(t)
        data = {"obs": t["obs"], "action": t["action"], "log_prob": t["log_prob"],
                "adv": adv, "ret": ret}  # fmt: skip
        # (T, S, N, ...) -> per seed (S, T, N, ...)
        data = jax.tree.map(lambda x: jnp.swapaxes(x, 0, 1), data)
        key, k_update = jax.vmap(lambda k: tuple(jax.random.split(k)))(key)
        agent, opt_state, stats = jax.vmap(update_one_seed)(
            state.agent, state.opt_state, data, k_update
        )
        obs_stats = jax.vmap(_stats_update)(state.stats, jnp.swapaxes(t["raw_obs"], 0, 1))
        episodes = jnp.sum(t["done"], axis=(0, 2))
        stats |= {
            "episodes": episodes,
            "episode_return": jnp.sum(t["finished"], axis=(0, 2)) / jnp.maximum(episodes, 1),
            "reward": jnp.mean(t["reward"], axis=(0, 2)) / s.reward_scale,
        }
        new = TrainState(agent, opt_state, obs_stats, env, obs, ep_ret, key, state.iteration + 1)
        return new, stats

    @jax.jit
    def period(state: TrainState):
        return jax.lax.scan(iteration, state, None, length=iterations)

    return Trainer(jax.jit(init), period, s)
