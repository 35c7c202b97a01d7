"""Gymnasium shells over the functional core: a single ``Env`` and a JAX-batched ``VectorEnv``."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, ClassVar, NamedTuple

import gymnasium as gym
import jax
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from jax import numpy as jnp

from excavator_env.energy import LEDGER_KEYS
from excavator_env.envs.core import (
    DEFAULT_CONTROL_DT,
    DEFAULT_SIM_DT,
    OBS_BOUND,
    OBS_SIZE,
    EnvParams,
    EnvState,
    Excavator,
    check_params,
    default_params,
)  # fmt: skip
from excavator_env.envs.core import reset as core_reset
from excavator_env.envs.core import step as core_step
from excavator_env.envs.transfer import FlatLayout, HostLayout, pack
from excavator_env.envs.vector import autoreset_functions

ACTION_NAMES = {
    "valves": ("boom", "arm", "bucket"),
    "pump": ("pump",),
    "pump_valves": ("pump", "boom", "arm", "bucket"),
}
# [J] the ended episode's ledger by category as flat keys, in the info of an episode's last
# step (single env and SB3 VecEnv): what Monitor/VecMonitor(info_keywords=...) can record
LEDGER_INFO_KEYS = {key: f"ledger/{key}" for key in LEDGER_KEYS}
SEED_BITS = 31  # unseeded resets draw their JAX seed from the env's np_random in [0, 2^31)
# Keys are raw uint32 pairs (jax.random.PRNGKey), so that a batched select can pick between them


def check_actions(actions: Any, shape: tuple[int, ...], mode: str) -> np.ndarray:
    """Actions as float32, or a ValueError naming the shape or the first non-finite entry."""
    array = np.asarray(actions, dtype=np.float32)
    if array.shape != shape:
        raise ValueError(f"action: shape {array.shape} given, {shape} expected (mode {mode!r})")
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        index = tuple(int(i) for i in bad[0])
        name = ACTION_NAMES[mode][index[-1]]
        raise ValueError(
            f"action{list(index)} ({name}) is {array[index]}: actions must be finite, in [-1, 1]"
        )
    return array


SUPPORTED_AUTORESET = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)


def autoreset_mode_of(mode: AutoresetMode | str) -> AutoresetMode:
    """The mode from the enum, its value (``"NextStep"``) or its name (``"NEXT_STEP"``); a
    ValueError listing the accepted spellings otherwise."""
    given = mode
    if isinstance(mode, str) and mode in AutoresetMode.__members__:
        mode = AutoresetMode[mode]
    try:
        mode = AutoresetMode(mode)
    except ValueError:
        mode = None
    if mode not in SUPPORTED_AUTORESET:
        spellings = [f"{m.name!r} or {m.value!r}" for m in SUPPORTED_AUTORESET]
        raise ValueError(f"autoreset_mode: {given!r}; supported: {', '.join(spellings)}")
    return mode


class SingleFunctions(NamedTuple):
    """One configuration's compiled ``reset(key, params) -> (obs, state)`` and ``step(state,
    action, params) -> (state, packed)``, state and params as :class:`FlatLayout` buffers:
    ``packed`` holds the observation, then ``(reward, terminated, truncated, info)``, every one
    a scalar, laid out as ``scalars`` says."""

    reset: Callable
    step: Callable
    state: FlatLayout
    scalars: Any  # treedef of (reward, terminated, truncated, info)


@functools.cache
def single_functions(core: Excavator, layout: FlatLayout) -> SingleFunctions:
    """Compiled once per configuration (a frozen dataclass, hashed by value) and params
    ``layout``, and shared by every env of them. The configuration is bound, not a static
    argument: jit's static-argument path cost 0.45 ms a call. Params are buffers passed on
    every call, so that ``set_params`` with params of the same layout never recompiles; state
    and params cross as one buffer per dtype (:mod:`excavator_env.envs.transfer`).

    The layouts come from jitted functions' ``eval_shape``, whose traces the compiled reset and
    step reuse: the core is traced once, not once for its shapes and again to compile it."""
    reset_tree = jax.jit(
        lambda key, param_buffers: core_reset(core, key, layout.unpack(param_buffers))
    )
    key = jax.ShapeDtypeStruct((2,), jnp.uint32)
    state = FlatLayout.of(reset_tree.eval_shape(key, layout.structs())[1])

    def reset(key, param_buffers):
        obs, new = reset_tree(key, param_buffers)
        return obs, state.pack(new)

    @jax.jit
    def step_tree(state_buffers, action, param_buffers):
        obs, new, reward, terminated, truncated, info = core_step(
            core, None, state.unpack(state_buffers), action, layout.unpack(param_buffers)
        )
        return state.pack(new), (obs, (reward, terminated, truncated, info._asdict()))

    def step(state_buffers, action, param_buffers):
        new, host = step_tree(state_buffers, action, param_buffers)
        return new, pack(host, 0)

    action = jax.ShapeDtypeStruct((core.action_size,), jnp.float32)
    _, (_, scalars) = step_tree.eval_shape(state.structs(), action, layout.structs())
    leaves, treedef = jax.tree.flatten(scalars)
    if any(leaf.shape for leaf in leaves):
        raise ValueError("single_functions: every step output but the observation must be scalar")
    return SingleFunctions(jax.jit(reset), jax.jit(step), state, treedef)


def _spaces(core: Excavator) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    observation = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (OBS_SIZE,), np.float32)
    action = gym.spaces.Box(-1.0, 1.0, (core.action_size,), np.float32)
    return observation, action


class ExcavatorEnv(gym.Env):
    """An excavator front on a hydraulic circuit following a JCMAS cycle with the least energy lost.

    ## Description

    The plant (excavator_env.circuits) integrates at ``sim_dt``, the agent acts every
    ``control_dt``. The cycle's reference strokes come from bucket-tip waypoints
    (docs/cycles.md). An operator controller tracks them and its spool commands are always
    observed: in ``pump`` mode they move the spools, otherwise they are a suggestion.

    ## Action space

    ``Box(-1, 1, (n,), float32)``, ``[pump, boom, arm, bucket]`` restricted to the mode:

    | mode | entries | circuits |
    |---|---|---|
    | ``valves`` | boom, arm, bucket spools (> 0 extends) | ``open_centre``, ``load_sensing`` |
    | ``pump`` | pump | ``open_centre`` (drive speed), ``electro_hydraulic`` (displacement) |
    | ``pump_valves`` | pump, boom, arm, bucket | ``open_centre``, ``electro_hydraulic`` |

    The pump entry maps linearly onto [0, 1] of full displacement (EH) or onto [min, max] drive
    speed (open centre, ``DriveParams``). Values outside [-1, 1] are clipped. NaN or infinite
    entries raise a ValueError naming the entry.

    ## Observation space

    ``Box(-10, 10, (32,), float32)``, each entry O(1) (clipped to the bounds); entry by entry
    with units in ``excavator_env.envs.core.OBSERVATION_TABLE`` and docs/environments.md:

    | index | observation (boom, arm, bucket where 3) | scaling |
    |---|---|---|
    | 0-2 | strokes [m] | ``2 x / stroke - 1`` |
    | 3-5 | rod velocities [m/s] | over the speed at which the rated pump flow fills the rod side |
    | 6-8, 9-11 | cap-side, rod-side chamber pressures [Pa] | gauge, over the highest relief |
    | 12, 13 | pump delivery and LS pressure [Pa] | gauge, over the highest relief |
    | 14, 15 | displacement fraction [-], drive speed [rad/s] | -, over nominal |
    | 16-18 | reference strokes at the end of this step [m] | as strokes |
    | 19-27 | reference strokes 0.1, 0.2, 0.5 s later (3 each) | as strokes |
    | 28-30 | the operator's spool commands for this step | [-1, 1] |
    | 31 | cycle phase | step / cycle steps |

    ## Rewards

    ``r = -sum_k w_k E_k / E_scale - w_tr mean_i (e_i / (0.03 stroke_i))^2 - P``: ``E_k`` is
    the step's energy in ledger category ``k`` [J] (DESIGN.md 4), over every category that the
    input splits into (losses, actuator work, stored energy, residual). By default every
    ``w_k = 1``: the energy part is minus the step's input energy, so energy parked in the front
    or the oil, or left unattributed, is paid for too. ``E_scale`` is the machine's rated
    hydraulic power over one step. ``e_i`` is the stroke error after the step, and ``w_tr = 1``
    costs as much as one scale of energy at DESIGN.md's 3 % RMS tracking bound. ``P`` is paid
    on a terminating step only: the cycle's steps left, plus one, times a bound on one step's
    cost, plus 1, so ending early never pays (docs/learning.md). Every term is in
    ``info["reward_terms"]`` (``energy_<k>``, ``tracking``, ``terminal``) and they sum to the
    reward. ``info`` also holds ``ledger_step``, ``ledger`` (the episode's cumulative energies)
    and ``residual``; an episode's last step adds its ledger as flat keys ``ledger/<key>`` [J],
    for ``Monitor(info_keywords=...)``.

    ## Starting state

    At rest at the cycle's first pose, the chambers holding the load, the pump side at its
    circuit's standby equilibrium (spools centred; an EH pump idling under ``pump_margin_pid``).
    ``randomisation`` (:func:`excavator_env.envs.core.randomisation_params`) draws a start step,
    stroke noise, payload and oil temperature from the reset key. It is off by default, and then
    every seed gives the same episode.

    ## Episode end

    Truncation at the end of the cycle. Termination only if a stroke error exceeds 25 % of its
    stroke: the front has left the cycle.

    ## Arguments

    ``machine`` (``jcb_micro``, ``casoli_9t``), ``circuit``, ``cycle`` (``jcmas_digging``,
    ``jcmas_levelling``), ``action_mode``, ``reward`` (``{"weights": {ledger_key: w},
    "tracking": w}``), ``control_dt`` [s], ``sim_dt`` [s], ``render_mode`` (``"rgb_array"``),
    ``randomisation`` (``{"start_offset": steps, "start_noise": -, "payload_max": kg,
    "temperature_range": K}``, each 0 if left out).

    ## Version history

    * v0: first release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        machine: str = "jcb_micro",
        circuit: str = "open_centre",
        cycle: str = "jcmas_digging",
        action_mode: str = "valves",
        reward: dict[str, Any] | None = None,
        control_dt: float = DEFAULT_CONTROL_DT,
        sim_dt: float = DEFAULT_SIM_DT,
        render_mode: str | None = None,
        randomisation: dict[str, Any] | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r}; supported: ['rgb_array']")
        self.core = Excavator.make(machine, circuit, cycle, action_mode, control_dt, sim_dt)
        self.set_params(default_params(self.core, reward, randomisation))
        self.observation_space, self.action_space = _spaces(self.core)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / control_dt)}
        self._chain = None  # JAX key chain of this env's episodes
        self._state = None  # the episode's state as its layout's device buffers

    def set_params(self, params: EnvParams) -> None:
        """Replace the params pytree (domain randomisation, other reward weights). The step
        reads them as one device buffer per dtype (:class:`FlatLayout`), put there once;
        params of the same structure and shapes share the compiled step."""
        check_params(params)
        self.params = params
        self._renderer = None  # its figure shows the old params' reference path
        layout = FlatLayout.of(params)
        self._functions = single_functions(self.core, layout)
        self._params = jax.device_put(layout.pack(params, np))

    def __getstate__(self) -> dict[str, Any]:
        # the compiled functions do not pickle (SubprocVecEnv, copies): rebuilt from the cache;
        # the figure is redrawn on the next render
        return {k: v for k, v in self.__dict__.items() if k not in ("_functions", "_renderer")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._functions = single_functions(self.core, FlatLayout.of(self.params))
        self._renderer = None

    @property
    def state(self) -> EnvState | None:
        """The current episode's state (None before the first reset), unpacked from the
        device buffers the compiled step keeps it in."""
        return None if self._state is None else self._functions.state.unpack(self._state)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None or self._chain is None:
            start = seed if seed is not None else int(self.np_random.integers(2**SEED_BITS))
            self._chain = jax.random.PRNGKey(start)
        self._chain, key = jax.random.split(self._chain)
        obs, self._state = self._functions.reset(key, self._params)
        return np.asarray(obs), {}

    def step(self, action):
        if self._state is None:
            raise RuntimeError("step before reset: call reset() first")
        action = check_actions(action, self.action_space.shape, self.core.action_mode)
        self._state, packed = self._functions.step(self._state, action, self._params)
        packed = np.asarray(packed)
        reward, terminated, truncated, info = jax.tree.unflatten(
            self._functions.scalars, packed[OBS_SIZE:].tolist()
        )
        if terminated or truncated:
            info.update({name: info["ledger"][key] for key, name in LEDGER_INFO_KEYS.items()})
        return packed[:OBS_SIZE].astype(np.float32), reward, bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode != "rgb_array" or self._state is None:
            return None
        if self._renderer is None:
            from excavator_env.envs.render import FrameRenderer

            self._renderer = FrameRenderer(self.core, self.params)
        return self._renderer.frame(self.state)


class ExcavatorVectorEnv(VectorEnv):
    """``num_envs`` excavators in one jitted, vmapped step with the reset fused in.

    Spaces, reward and ``info`` as :class:`ExcavatorEnv`, batched; ``info`` is a dict of arrays
    with a leading ``num_envs`` axis. ``autoreset_mode`` is ``NEXT_STEP`` (Gymnasium's default:
    the step after an episode ends resets that env and ignores its action) or ``SAME_STEP`` (the
    ending step returns the first observation of the next episode, the last one in
    ``info["final_obs"]``, masked by ``info["_final_obs"]``). ``params`` may carry a leading
    ``num_envs`` axis (per-env params) or be shared. Seeding: env ``i`` reset with seed ``s``
    runs the episodes of an :class:`ExcavatorEnv` reset with seed ``s + i``.
    """

    def __init__(
        self,
        num_envs: int = 1,
        machine: str = "jcb_micro",
        circuit: str = "open_centre",
        cycle: str = "jcmas_digging",
        action_mode: str = "valves",
        reward: dict[str, Any] | None = None,
        control_dt: float = DEFAULT_CONTROL_DT,
        sim_dt: float = DEFAULT_SIM_DT,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        params: EnvParams | None = None,
        render_mode: str | None = None,
        randomisation: dict[str, Any] | None = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError("render_mode: the vector env does not render; use ExcavatorEnv")
        mode = autoreset_mode_of(autoreset_mode)
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs: must be an integer >= 1, got {num_envs!r}")
        if params is not None and (reward is not None or randomisation is not None):
            raise ValueError("params: given with reward or randomisation; set those in params")
        self.core = Excavator.make(machine, circuit, cycle, action_mode, control_dt, sim_dt)
        self.num_envs = num_envs
        self._mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.single_observation_space, self.single_action_space = _spaces(self.core)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        if params is None:
            params = default_params(self.core, reward, randomisation)
        self.set_params(params)
        self._carry = None

    @property
    def params(self) -> EnvParams:
        """The params pytree, compiled into the batched step; replace it with :meth:`set_params`."""
        return self._params

    def set_params(self, params: EnvParams) -> None:
        """Replace the params (shared, or with a leading ``num_envs`` axis); recompiles the step."""
        check_params(params)
        self._params = params
        self._batched = batched_functions(self.core, params, self.num_envs, self._mode)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if seed is None:
            seed = int(np.random.default_rng().integers(2**SEED_BITS))
        seeds = (
            list(seed)
            if isinstance(seed, list | tuple)
            else [seed + i for i in range(self.num_envs)]
        )
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: {len(seeds)} seeds given for {self.num_envs} envs")
        chains = jax.vmap(jax.random.PRNGKey)(jnp.asarray(seeds, dtype=jnp.uint32))
        obs, self._carry = self._batched.reset(chains)
        return np.asarray(obs), {}

    def step(self, actions):
        if self._carry is None:
            raise RuntimeError("step before reset: call reset() first")
        actions = check_actions(actions, self.action_space.shape, self.core.action_mode)
        self._carry, packed = self._batched.step(self._carry, jnp.asarray(actions))
        return self._batched.layout.unpack(np.asarray(packed))


class Batched(NamedTuple):
    """The jitted batched reset and step of a vector env (shared by the SB3 shell).

    ``step(carry, actions) -> (carry, packed)``: ``packed`` (num_envs, width) holds every output
    the host reads (:class:`HostLayout`); ``layout.unpack`` splits it.
    """

    reset: Callable
    step: Callable
    layout: HostLayout


def batched_functions(core: Excavator, params: EnvParams, num_envs: int, mode: AutoresetMode):
    """Jitted ``reset(chains)`` and ``step(carry, actions)`` over ``num_envs``, ``params`` bound
    (:func:`excavator_env.envs.vector.autoreset_functions` in the Gymnasium ``mode``).

    ``params`` with a leading ``num_envs`` axis on every leaf is per env, otherwise shared. They
    are compiled in as constants: passed on every call, their 166 leaves cost a tenth of a
    batched step at 1,024 envs in dispatch and in work XLA can no longer fold
    (benchmarks/throughput.py).
    """
    leaves = jax.tree.leaves(params)
    per_env = all(np.ndim(x) >= 1 and np.shape(x)[0] == num_envs for x in leaves) and num_envs > 1
    batched = autoreset_functions(core, num_envs, mode == AutoresetMode.SAME_STEP, per_env)
    # jitted for their shapes: the compiled reset and step reuse these traces
    reset = jax.jit(lambda chains: batched.reset(chains, params))
    step = jax.jit(lambda carry, actions: batched.step(carry, actions, params))

    def host_step(carry, actions):
        obs, carry, *outputs = step(carry, actions)
        return carry, pack((obs, *outputs), 1)

    chains = jax.ShapeDtypeStruct((num_envs, 2), jnp.uint32)
    carry = reset.eval_shape(chains)[1]
    actions = jax.ShapeDtypeStruct((num_envs, core.action_size), jnp.float32)
    obs, _, *outputs = step.eval_shape(carry, actions)
    return Batched(reset, jax.jit(host_step), HostLayout.of((obs, *outputs)))
