"""A warm start for PPO: the actor fitted to a teacher law's actions, the critic to its returns.

From a random Gaussian policy, PPO on the electro-hydraulic pump's displacement (``pump`` mode)
collapses: cutting the displacement pays on the step, the operator's lag costs later, and in
1.6 M steps the deterministic policy starved the block until the episode terminated (input
548 J, stroke error 25 %; docs/learning.md). So the policy may start from a teacher: a
strategy's own pump law (:data:`baselines.STRATEGIES`) run on exactly what the policy observes
(the pump and LS pressures, the operator's spool commands), the operator's spools for the valve
entries. Its episodes, from the training's randomised starts, give the actor's targets
(behaviour cloning, least squares on the action mean) and the critic's (discounted returns,
counted only where the rollout runs at least :data:`RETURN_HORIZON` steps past them). PPO then
moves the policy from there. The teacher is a baseline's law, never a learned trace.

The clone is memoryless where the PID has an integral, and fitted only on the states the
teacher visits; its own errors lead elsewhere. DAgger rounds (Ross, Gordon & Bagnell,
AISTATS 2011) let the fitted actor drive further episodes, labelled by the teacher run on the
same observations, and fit again on everything collected.
"""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax
import optax
from jax import Array
from jax import numpy as jnp

from baselines import STRATEGIES, Strategy
from excavator_env.envs.core import (
    OBS_LS_PRESSURE,
    OBS_OPERATOR_SPOOL,
    OBS_PUMP_PRESSURE,
    EnvParams,
    Excavator,
    speed_fraction,
)  # fmt: skip
from excavator_env.envs.episode import Act
from excavator_env.envs.vector import autoreset_functions
from experiments.trainers.jax_ppo import (
    ActorCritic,
    ObsStats,
    PPOSettings,
    TrainState,
    _apply,
    _optimiser,
    _standardise,
)  # fmt: skip

RETURN_HORIZON = 300  # [control steps] 3 / (1 - gamma) at gamma 0.99: the tail left out weighs
# gamma^300 = 5 % of a step's return; the critic's targets need that much rollout after them
LEARNING_RATE = 1e-3  # [-] Adam's, for both fits
MINIBATCH = 4096  # [samples]


def teacher(core: Excavator, params: EnvParams, strategy: str) -> tuple[Act, Any]:
    """``strategy``'s pump command as a controller of the env's observation, ``(act, carry0)``.

    On the electro-hydraulic pump, its pump law: pressures decoded from the observation, the
    operator's spool commands for the law's input and for the action's valve entries
    (``pump_valves``). On open centre, its drive speed, a constant (``fixed_pump_open_centre``'s
    nominal speed or ``tuned_drive_speed``'s)."""
    from experiments.config import RunConfig
    from experiments.simulate import tracking_inputs

    s = STRATEGIES.get(strategy)
    if s is None or not _teaches(s, core.circuit_name):
        usable = sorted(n for n, t in STRATEGIES.items() if _teaches(t, core.circuit_name))
        raise ValueError(f"algorithm.imitate.teacher: {strategy!r} has no pump command on "
                         f"circuit {core.circuit_name!r}; teachers: {usable}")  # fmt: skip
    if core.action_mode not in ("pump", "pump_valves"):
        raise ValueError(f"algorithm.imitate: action_mode {core.action_mode!r} has no pump entry")
    inputs = tracking_inputs(RunConfig(machine={"name": core.machine_name}, strategy=strategy,
                                       cycle=core.cycle_name))  # fmt: skip
    if s.pump_law is None:  # open centre: the drive speed, as the env maps its pump entry
        fraction = speed_fraction(params.machine.drive, inputs.speed)
        constant = jnp.reshape(2.0 * fraction - 1.0, (1,)).astype(jnp.float32)
        return (lambda carry, obs: (constant, carry)), ()
    law, law_params = inputs.pump_law, inputs.pump_params
    p_tank, scale = params.machine.fluid.p_tank, params.pressure_scale

    def act(carry: Any, obs: Array) -> tuple[Array, Any]:
        p_pump = obs[OBS_PUMP_PRESSURE] * scale + p_tank
        p_ls = obs[OBS_LS_PRESSURE] * scale + p_tank
        spool = obs[OBS_OPERATOR_SPOOL]
        displacement, carry = law.update(law_params, carry, p_pump, p_ls, spool, core.control_dt)
        pump = jnp.reshape(2.0 * displacement - 1.0, (1,))
        return (pump if core.action_mode == "pump" else jnp.concatenate([pump, spool])), carry

    return act, law.init(law_params)


def _teaches(s: Strategy, circuit: str) -> bool:
    """Whether strategy ``s`` commands a pump on ``circuit``: a pump law, or on open centre a
    drive speed (every open-centre strategy's, constant)."""
    return (
        s.circuit == circuit
        and (s.pump_law is not None or circuit == "open_centre")
        and (s.kind in ("baseline", "reference"))
    )


class Student(eqx.Module):
    """A fitted actor as a driver of :func:`collect`: its action mean, clipped as the env
    clips it."""

    agent: ActorCritic
    stats: ObsStats
    settings: PPOSettings = eqx.field(static=True)

    def act(self, obs: Array) -> Array:
        mean, _ = _apply(self.agent, _standardise(self.settings, self.stats, obs))
        return jnp.clip(mean, -1.0, 1.0)


def collect(
    core: Excavator, params: EnvParams, act: Act, carry0: Any, key: Array, num_envs: int,
    n_steps: int, student: Student | None = None,
) -> dict[str, Array]:  # fmt: skip
    """``n_steps`` of ``num_envs`` envs, each ending episode reset (SB3's same-step reset) with
    the teacher's memory; leaves (n_steps, num_envs, ...). The teacher drives the envs, or, with
    a ``student``, the student's deterministic action does while the teacher, run on the same
    observations, labels them (``action``): a DAgger round (module docstring)."""
    envs = autoreset_functions(core, num_envs, same_step=True)
    batched_act = jax.vmap(act)
    carry0s = jax.tree.map(lambda x: jnp.broadcast_to(x, (num_envs, *jnp.shape(x))), carry0)

    def one(loop, _):
        obs, env, carry = loop
        action, carry = batched_act(carry, obs)
        drive = action if student is None else student.act(obs)
        next_obs, env, reward, terminated, truncated, _ = envs.step(env, drive, params)
        done = terminated | truncated
        carry = jax.tree.map(
            lambda c, c0: jnp.where(jnp.reshape(done, done.shape + (1,) * (c.ndim - 1)), c0, c),
            carry, carry0s,
        )  # fmt: skip
        return (next_obs, env, carry), {"obs": obs, "action": action, "reward": reward,
                                        "done": done}  # fmt: skip

    obs, env = envs.reset(jax.random.split(key, num_envs), params)
    _, data = jax.lax.scan(one, (obs, env, carry0s), None, length=n_steps)
    return data


def _returns(s: PPOSettings, data: dict[str, Array]) -> Array:
    """Discounted returns (scaled as PPO's value targets), zero past the rollout's end."""

    def back(future, x):
        ret = x["reward"] * s.reward_scale + s.gamma * (1.0 - x["done"]) * future
        return ret, ret

    inputs = {"reward": data["reward"], "done": data["done"].astype(jnp.float32)}
    _, ret = jax.lax.scan(back, jnp.zeros_like(data["reward"][0]), inputs, reverse=True)
    return ret


def fit(
    s: PPOSettings, agent: ActorCritic, data: dict[str, Array], epochs: int, key: Array
) -> tuple[ActorCritic, ObsStats, dict[str, Array]]:
    """The agent with its actor's mean fitted to the teacher's actions and its critic to the
    returns, the observation statistics of the teacher's episodes, and the final losses."""
    n_steps = data["obs"].shape[0]
    if n_steps <= RETURN_HORIZON:
        raise ValueError(f"algorithm.imitate.steps: {n_steps} must exceed the return horizon "
                         f"{RETURN_HORIZON}")  # fmt: skip
    raw = data["obs"].reshape(-1, data["obs"].shape[-1])
    stats = ObsStats(jnp.mean(raw, axis=0), jnp.var(raw, axis=0), jnp.asarray(raw.shape[0], float))
    kept = n_steps - RETURN_HORIZON
    obs = _standardise(s, stats, data["obs"][:kept]).reshape(-1, raw.shape[-1])
    action = jnp.clip(data["action"][:kept], -1.0, 1.0).reshape(obs.shape[0], -1)
    ret = _returns(s, data)[:kept].reshape(-1)
    optimiser = optax.adam(LEARNING_RATE)
    params, static = eqx.partition(agent, eqx.is_inexact_array)

    def loss(p, idx):
        mean, value = _apply(eqx.combine(p, static), obs[idx])
        actor, critic = jnp.mean((mean - action[idx]) ** 2), jnp.mean((value - ret[idx]) ** 2)
        return actor + critic, {"actor_mse": actor, "critic_mse": critic}

    n_batches = max(1, obs.shape[0] // MINIBATCH)

    def epoch(carry, k):
        def batch(carry, idx):
            p, opt = carry
            grads, losses = jax.grad(loss, has_aux=True)(p, idx)
            updates, opt = optimiser.update(grads, opt, p)
            return (optax.apply_updates(p, updates), opt), losses

        order = jax.random.permutation(k, obs.shape[0])[: n_batches * MINIBATCH]
        return jax.lax.scan(batch, carry, order.reshape(n_batches, -1))

    (params, _), losses = jax.lax.scan(epoch, (params, optimiser.init(params)),
                                       jax.random.split(key, epochs))  # fmt: skip
    return eqx.combine(params, static), stats, jax.tree.map(lambda x: x[-1, -1], losses)


def warm_start(
    core: Excavator, params: EnvParams, s: PPOSettings, state: TrainState, strategy: str,
    num_envs: int, n_steps: int, epochs: int, dagger_rounds: int = 0,
) -> tuple[TrainState, dict[str, float]]:  # fmt: skip
    """The training state of one seed with its agent and observation statistics fitted to the
    teacher ``strategy``'s episodes (the optimiser's state restarted); the fit's losses. Each of
    ``dagger_rounds`` then adds ``num_envs`` episodes driven by the fitted actor and labelled by
    the teacher, and fits again on everything collected."""
    act, carry0 = teacher(core, params, strategy)
    k_collect, k_fit = jax.random.split(jax.random.fold_in(state.key[0], 1))
    collect_compiled = jax.jit(collect, static_argnums=(0, 2, 5, 6))
    fit_compiled = jax.jit(fit, static_argnums=(0, 3))
    data = collect_compiled(core, params, act, carry0, k_collect, num_envs, n_steps)
    agent = jax.tree.map(lambda x: x[0], state.agent)
    agent, stats, losses = fit_compiled(s, agent, data, epochs, k_fit)
    for k in jax.random.split(jax.random.fold_in(k_collect, 1), dagger_rounds):
        k_round, k_refit = jax.random.split(k)
        driven = collect_compiled(core, params, act, carry0, k_round, num_envs, n_steps,
                           Student(agent, stats, s))  # fmt: skip
        data = jax.tree.map(lambda a, b: jnp.concatenate([a, b], axis=1), data, driven)
        agent, stats, losses = fit_compiled(s, agent, data, epochs, k_refit)
    agent = eqx.tree_at(lambda a: a.log_std, agent, jnp.full_like(agent.log_std, s.log_std_init))
    stacked = jax.tree.map(lambda x: x[None], agent)
    opt_state = jax.vmap(_optimiser(s).init)(stacked)
    stats = jax.tree.map(lambda x: x[None], stats)
    return state._replace(agent=stacked, opt_state=opt_state, stats=stats), {
        k: float(v) for k, v in losses.items()
    }
