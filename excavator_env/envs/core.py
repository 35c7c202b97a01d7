"""The task layer: the cycle as an RL task over a plant, as pure functions of explicit params.

``Excavator`` holds only static configuration (circuit, action mode, step sizes, cycle length);
everything physical or tunable lives in :class:`EnvParams`, a pytree passed on every call, so
``jax.vmap`` over params is domain randomisation or a sweep (gymnax 1.0's contract)::

    env = Excavator.make("jcb_micro", "open_centre", "jcmas_digging", action_mode="valves")
    params = env.default_params
    obs, state = env.reset(key, params)
    obs, state, reward, terminated, truncated, info = env.step(key, state, action, params)

``step`` never resets; the shells (:mod:`excavator_env.envs.gym_env`,
:mod:`excavator_env.envs.sb3`) reset as their APIs require. Actions are ``[pump, boom, arm,
bucket]`` restricted to the mode's entries (DESIGN.md section 5), each in [-1, 1]; values outside
are clipped. The core does not check for NaN (it runs under ``jit``); the shells do.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from types import ModuleType
from typing import Any, NamedTuple

import equinox as eqx
import jax
import numpy as np
from jax import Array
from jax import numpy as jnp

from controllers import operator, pump_margin
from excavator_env.circuits import get_circuit
from excavator_env.cycles import CYCLE_KINDS, get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.energy import LEDGER_KEYS, Ledger, ledger_add, ledger_init
from excavator_env.integrate import hold_substeps, n_substeps
from excavator_env.params import MACHINES, get_machine
from excavator_env.params.types import MachineParams
from excavator_env.plant import linkage
from excavator_env.rollout import settle, with_front

ACTION_MODES = ("valves", "pump", "pump_valves")
DEFAULT_CONTROL_DT = 0.02  # [s] the agent's interval (DESIGN.md 3: 50 Hz)
DEFAULT_SIM_DT = 0.002  # [s] the plant's step: the largest that passes DESIGN.md 3's convergence
# test on every circuit and machine (at 4 ms three of six fail: experiments/step_convergence.py)
# which modes each circuit can take: the LS pump has no command; the EH pump needs one
CIRCUIT_MODES = {
    "open_centre": ("valves", "pump", "pump_valves"),  # pump entry: drive speed
    "load_sensing": ("valves",),
    "electro_hydraulic": ("pump", "pump_valves"),  # pump entry: displacement
}
PREVIEW = (5, 10, 25)  # [control steps] reference preview: 0.1, 0.2 and 0.5 s at 50 Hz
TRACKING_BOUND = 0.03  # [-] DESIGN.md 5: RMS tracking bound, as a fraction of stroke
LOST_TRACK = 0.25  # [-] error (fraction of stroke) at which an episode terminates: off the cycle
ENERGY_KEYS = tuple(k for k in LEDGER_KEYS if k != "input")  # what input splits into
STATE_KEYS = ("actuator_work", "fluid_stored")  # state functions: energy stored, not spent
# [-] bound on one step's sum of |E_k| over ENERGY_KEYS, in energy scales: twice the largest
# seen under random actions (3.7, jcb_micro open centre at its top drive speed, whose input is
# 3 x the rated power: pump losses, speed above nominal; a lowered load's work counts twice, as
# negative actuator work and as the losses it feeds). tests/envs/test_reward.py checks it.
STEP_ENERGY_BOUND = 8.0
TERMINAL_MARGIN = 1.0  # [-] a terminated episode returns at least this less than a completed one
JOINTS = ("boom", "arm", "bucket")
# the observation's entries in the order _observation builds them: (quantity, unit, scaling to
# O(1)); docs/environments.md's table is checked against it (tests/envs/test_docs_tables.py)
OBSERVATION_TABLE = (
    *[(f"{j} stroke", "m", "2 x / stroke - 1") for j in JOINTS],
    *[(f"{j} rod velocity", "m/s", "v / (rated pump flow / rod-side area)") for j in JOINTS],
    *[(f"{j} cap-side pressure", "Pa", "gauge / highest relief setting") for j in JOINTS],
    *[(f"{j} rod-side pressure", "Pa", "gauge / highest relief setting") for j in JOINTS],
    ("pump delivery pressure", "Pa", "gauge / highest relief setting"),
    ("LS pressure", "Pa", "gauge / highest relief setting"),
    ("pump displacement fraction", "-", "as is, [0, 1]"),
    ("drive speed", "rad/s", "/ nominal speed"),
    *[(f"{j} reference stroke, {when}", "m", "as the strokes")
      for when in ("end of this step", *[f"{k * DEFAULT_CONTROL_DT:.1f} s later" for k in PREVIEW])
      for j in JOINTS],
    *[(f"{j} operator spool command", "-", "as is, [-1, 1]") for j in JOINTS],
    ("cycle phase", "-", "step / cycle steps"),
)  # fmt: skip
OBS_SIZE = len(OBSERVATION_TABLE)
_OBS_INDEX = {quantity: i for i, (quantity, _, _) in enumerate(OBSERVATION_TABLE)}
OBS_PUMP_PRESSURE = _OBS_INDEX["pump delivery pressure"]  # gauge, over EnvParams.pressure_scale
OBS_LS_PRESSURE = _OBS_INDEX["LS pressure"]
_SPOOL_START = _OBS_INDEX[f"{JOINTS[0]} operator spool command"]
OBS_OPERATOR_SPOOL = slice(_SPOOL_START, _SPOOL_START + len(JOINTS))  # the operator's commands
OBS_CYCLE_PHASE = _OBS_INDEX["cycle phase"]  # step / cycle steps
OBS_BOUND = 10.0  # [-] observations are clipped to +-this: finite bounds, far past physical values


class RewardParams(eqx.Module):
    """``r = -sum_k w_k E_k / energy_scale - tracking * mean_i (e_i / (0.03 stroke_i))^2``, minus
    the terminal penalty on a terminating step (:func:`terminal_penalty`).

    ``k`` runs over :data:`ENERGY_KEYS`, the categories that ``input`` splits into: with every
    weight 1 (the default) the energy part is minus the step's input energy.
    """

    weights: Array  # [-] per key of ENERGY_KEYS
    tracking: float  # [-] weight of the tracking penalty (1 at DESIGN.md's RMS bound)
    energy_scale: float  # [J] energy per step that counts as 1
    step_cost_bound: float  # [-] bound on one non-terminating step's cost, -r (reward_params)


class RandomisationParams(eqx.Module):
    """Per-episode randomness drawn from the reset key (all zero: the cycle as designed)."""

    start_offset: int  # [control steps] the episode starts at a uniform step in [0, this]
    start_noise: float  # [-] std of the start strokes' offset, as a fraction of stroke
    payload_max: float  # [kg] payload at the bucket, uniform in [0, this]
    temperature_range: float  # [K] oil temperature, uniform within +- this of the machine's


RANDOMISATION_LIMITS = {  # each key's accepted range (inclusive); why each bound is there:
    "start_offset": (0, None),  # [control steps] up to the cycle's last step (cycle-dependent)
    # [-] std: a 2.5-sigma start error stays inside LOST_TRACK, so noise alone rarely ends one
    "start_noise": (0.0, 0.1),
    "payload_max": (0.0, None),  # [kg] up to the front's own mass (machine-dependent)
    # [K] the Walther viscosity law is fitted at 40 and 100 C; +-40 K around the machines'
    # 22-50 C spans -18 to 90 C, the range an excavator's oil sees in service
    "temperature_range": (0.0, 40.0),
}


def randomisation_params(
    config: dict[str, Any] | None, machine: MachineParams, cycle_steps: int
) -> RandomisationParams:
    """:class:`RandomisationParams` from ``{field: value}`` (missing fields 0: off). Unknown
    keys, non-finite values and values outside :data:`RANDOMISATION_LIMITS` are errors naming
    the key: ``start_offset`` an integer below ``cycle_steps``, ``payload_max`` at most the
    front's mass (``machine.linkage.mass`` summed) [kg]."""
    config = dict(config or {})
    unknown = set(config) - set(RANDOMISATION_LIMITS)
    if unknown:
        raise ValueError(f"randomisation: unknown keys {sorted(unknown)}; "
                         f"known: {sorted(RANDOMISATION_LIMITS)}")  # fmt: skip
    upper = {"start_offset": cycle_steps - 1,
             "payload_max": float(np.sum(machine.linkage.mass))}  # fmt: skip
    values = {}
    for key, (low, high) in RANDOMISATION_LIMITS.items():
        value = config.get(key, low)
        high = upper.get(key, high)
        if key == "start_offset" and not (isinstance(value, int | np.integer)
                                          and not isinstance(value, bool)):  # fmt: skip
            raise ValueError(f"randomisation.start_offset: an integer number of control steps, "
                             f"got {value!r}")  # fmt: skip
        if not (np.isfinite(value) and low <= value <= high):
            raise ValueError(f"randomisation.{key}: {value!r} is outside [{low}, {high}]")
        values[key] = int(value) if key == "start_offset" else float(value)
    return RandomisationParams(**values)


class EnvParams(eqx.Module):
    """Everything an episode depends on, as data."""

    machine: MachineParams
    operator: operator.OperatorParams
    x_ref: Array  # [m] reference strokes at the end of each control step, (n_steps, 3)
    v_ref: Array  # [m/s] (n_steps, 3)
    # () int32 the cycle's control steps: x_ref and v_ref may run longer, holding the last pose
    # (cycles of different lengths padded into one batch), and nothing reads past this
    cycle_steps: Array
    theta_guess: Array  # [rad] joint angles of the cycle's first pose (branch for the start)
    reward: RewardParams
    randomisation: RandomisationParams
    pressure_scale: float  # [Pa] gauge pressure that observes as 1 (the highest setting)
    velocity_scale: Array  # [m/s] rod speed that observes as 1, (3,)
    # the plant at its standby equilibrium on ``machine`` (:func:`standby_state`): each episode
    # starts from its pump side, with the front at the episode's start pose
    standby: Any


class EnvState(eqx.Module):
    """Plant, operator, the step index into the cycle and the episode's ledger."""

    plant: Any
    operator: operator.OperatorState
    operator_spool: Array  # [-] the operator's spool commands for the coming step, (3,)
    step: Array  # () int32 index of the coming control step in the cycle
    ledger: Ledger
    payload: Array  # [kg] this episode's payload
    temperature: Array  # [K] this episode's oil temperature


class StepInfo(NamedTuple):
    """``info`` of a step: every value an array with a fixed structure (jit and vmap safe)."""

    ledger_step: dict[str, Array]  # [J] this step's energies per ledger key
    ledger: dict[str, Array]  # [J] the episode's cumulative energies
    reward_terms: dict[str, Array]  # [-] they sum to the reward
    residual: Array  # [J] the episode's cumulative ledger residual


@dataclass(frozen=True)
class Excavator:
    """Static configuration of the task; the functional API takes :class:`EnvParams`, whose
    ``cycle_steps`` sets the episode's length."""

    machine_name: str
    circuit_name: str
    cycle_name: str
    action_mode: str
    control_dt: float
    n_sub: int

    @staticmethod
    def make(
        machine: str = "jcb_micro",
        circuit: str = "open_centre",
        cycle: str = "jcmas_digging",
        action_mode: str = "valves",
        control_dt: float = DEFAULT_CONTROL_DT,
        sim_dt: float = DEFAULT_SIM_DT,
    ) -> Excavator:
        """Check the arguments and build the static configuration; errors name the argument."""
        if machine not in MACHINES:
            raise ValueError(
                f"machine: unknown {machine!r}; environments run on {sorted(MACHINES)}"
            )
        if circuit not in CIRCUIT_MODES:
            raise ValueError(f"circuit: unknown {circuit!r}; known: {sorted(CIRCUIT_MODES)}")
        if CYCLE_KINDS.get(cycle) != "tracking":
            tracking = sorted(c for c, k in CYCLE_KINDS.items() if k == "tracking")
            raise ValueError(
                f"cycle: {cycle!r} is not a tracking cycle; environments run {tracking}"
            )
        if action_mode not in CIRCUIT_MODES[circuit]:
            raise ValueError(
                f"action_mode: circuit {circuit!r} takes {list(CIRCUIT_MODES[circuit])}, "
                f"not {action_mode!r}"
            )
        return Excavator(
            machine, circuit, cycle, action_mode, control_dt, n_substeps(control_dt, sim_dt)
        )

    @property
    def circuit(self) -> ModuleType:
        return get_circuit(self.circuit_name)

    @property
    def action_size(self) -> int:
        return {"valves": 3, "pump": 1, "pump_valves": 4}[self.action_mode]

    @property
    def sim_dt(self) -> float:
        return self.control_dt / self.n_sub

    @property
    def default_params(self) -> EnvParams:
        """Params of the machine, its operator and the cycle, default reward, no randomness."""
        return default_params(self)

    def reset(self, key: Array, params: EnvParams) -> tuple[Array, EnvState]:
        """A new episode from ``key``: start step, start pose, payload, oil temperature."""
        return reset(self, key, params)

    def step(
        self, key: Array, state: EnvState, action: Array, params: EnvParams
    ) -> tuple[Array, EnvState, Array, Array, Array, StepInfo]:
        """One control step; ``(obs, state, reward, terminated, truncated, info)``, no reset."""
        return step(self, key, state, action, params)


def reward_weights(config: dict[str, Any] | None = None) -> tuple[dict[str, float], float]:
    """Weights per key of :data:`ENERGY_KEYS` and the tracking weight from ``{"weights":
    {ledger_key: w}, "tracking": w}``.

    ``weights.input`` (default 1) weighs every category that ``input`` splits into; a category
    named as well takes its own weight instead. ``residual`` always takes the input's: energy the
    ledger cannot place is charged as input. Every weight is finite and >= 0; ``actuator_work``
    and ``fluid_stored`` (state functions) may not exceed the input's, or returning stored energy
    would pay more than storing it cost; weights and tracking all 0 leave nothing to learn. Each
    error names its key.
    """
    config = dict(config or {})
    unknown = set(config) - {"weights", "tracking"}
    if unknown:
        raise ValueError(f"reward: unknown keys {sorted(unknown)}; known: ['tracking', 'weights']")
    given = dict(config.get("weights", {}))
    for key, value in given.items():
        if key not in LEDGER_KEYS or key == "residual":
            raise ValueError(
                f"reward.weights.{key}: not a weighable ledger key; known: {list(LEDGER_KEYS[:-1])}"
            )
        if not (np.isfinite(value) and value >= 0.0):
            raise ValueError(f"reward.weights.{key}: must be finite and >= 0, got {value}")
    w_input = float(given.get("input", 1.0))
    weights = {key: float(given.get(key, w_input)) for key in ENERGY_KEYS}
    weights["residual"] = w_input
    for key in STATE_KEYS:
        if weights[key] > w_input:
            raise ValueError(
                f"reward.weights.{key}: {weights[key]} exceeds the input's weight {w_input}; a "
                "state function may weigh at most as much as the input"
            )
    tracking = float(config.get("tracking", 1.0))
    if not (np.isfinite(tracking) and tracking >= 0.0):
        raise ValueError(f"reward.tracking: must be finite and >= 0, got {tracking}")
    if tracking == 0.0 and not any(weights.values()):
        raise ValueError("reward: every weight and tracking are 0; the reward would be constant")
    return weights, tracking


def reward_params(
    machine: MachineParams, control_dt: float, config: dict[str, Any] | None = None
) -> RewardParams:
    """Reward weights from ``config`` (:func:`reward_weights`). The energy scale is the
    machine's rated hydraulic power (pump flow at the highest pressure setting) over one control
    step; the step-cost bound is the largest weight times :data:`STEP_ENERGY_BOUND` plus the
    tracking term at the termination error, :data:`LOST_TRACK`, on every actuator."""
    weights, tracking = reward_weights(config)
    power = _rated_flow(machine) * _pressure_scale(machine)  # [W]
    off_track = tracking * (LOST_TRACK / TRACKING_BOUND) ** 2  # every actuator at LOST_TRACK
    bound = max(weights.values()) * STEP_ENERGY_BOUND + off_track
    return RewardParams(
        weights=jnp.array([weights[k] for k in ENERGY_KEYS]),
        tracking=tracking,
        energy_scale=float(power * control_dt),
        step_cost_bound=float(bound),
    )


def terminal_penalty(reward: RewardParams, steps_left: Array) -> Array:
    """[-] what terminating costs with ``steps_left`` control steps of the cycle still to run
    (the terminating one included): one bound more than those steps could cost, so that no
    return of the terminating step itself can make up for it, plus a margin. Any episode that
    completes the cycle from the same state returns more."""
    return (steps_left + 1) * reward.step_cost_bound + TERMINAL_MARGIN


def reward_terms(
    reward: RewardParams,
    energies: dict[str, Array],
    error: Array,
    terminated: Array | None = None,
    steps_left: Array | None = None,
) -> dict[str, Array]:
    """The reward's terms (they sum to it) from a step's energies [J] per ledger key, the stroke
    errors as fractions of stroke, shape (..., 3), and, for a step that may terminate, whether it
    did and the cycle's steps left from it; leading axes batch (e.g. time)."""
    terms = {
        f"energy_{k}": -reward.weights[i] * energies[k] / reward.energy_scale
        for i, k in enumerate(ENERGY_KEYS)
    }
    terms["tracking"] = -reward.tracking * jnp.mean((error / TRACKING_BOUND) ** 2, axis=-1)
    if terminated is not None:
        penalty = terminal_penalty(reward, steps_left)
        terms["terminal"] = -jnp.where(terminated, penalty, jnp.zeros_like(penalty))
    return terms


def _rated_flow(machine: MachineParams) -> float:
    """[m^3/s] the variable pump's ideal full-stroke flow at the nominal drive speed."""
    displacement = machine.ls.pump.hydraulics.displacement
    return displacement / (2.0 * np.pi) * machine.drive.speed_nominal


def _pressure_scale(machine: MachineParams) -> float:
    """[Pa] the highest gauge pressure any circuit of the machine is set to."""
    p_t = machine.fluid.p_tank
    reliefs = np.concatenate(
        [np.asarray(machine.relief.p_crack), np.asarray(machine.ls.relief.p_crack)]
    )
    return float(np.max(reliefs) - p_t)


def default_params(
    env: Excavator,
    reward: dict[str, Any] | None = None,
    randomisation: dict[str, Any] | None = None,
) -> EnvParams:
    """:class:`EnvParams` for ``env`` with the reward config ``reward`` (:func:`reward_params`)
    and the per-episode ``randomisation`` (:func:`randomisation_params`; default: off, every
    reset gives the same episode whatever its key)."""
    machine = get_machine(env.machine_name)
    cycle = get_cycle(env.cycle_name, machine, env.control_dt)
    cyl = machine.cylinders
    theta_guess = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
    return EnvParams(
        machine=machine,
        operator=operator.default_params(machine, env.circuit_name),
        x_ref=jnp.asarray(cycle.x_ref),
        v_ref=jnp.asarray(cycle.v_ref),
        cycle_steps=jnp.asarray(cycle.n_steps, jnp.int32),
        theta_guess=theta_guess,
        reward=reward_params(machine, env.control_dt, reward),
        randomisation=randomisation_params(randomisation, machine, cycle.n_steps),
        pressure_scale=_pressure_scale(machine),
        # the whole pump flow into one rod side
        velocity_scale=jnp.asarray(_rated_flow(machine) / cyl.area_b),
        standby=standby_state(env, machine, theta_guess),
    )


def with_references(
    params: EnvParams, x_ref: Array, v_ref: Array, cycle_steps: int | None = None
) -> EnvParams:
    """``params`` on other references [m], [m/s] (n_steps, 3): a cut or another cycle, of
    ``cycle_steps`` control steps (default: every row), or a cycle padded longer for a batch."""
    steps = x_ref.shape[0] if cycle_steps is None else cycle_steps
    return eqx.tree_at(lambda p: (p.x_ref, p.v_ref, p.cycle_steps), params,
                       (x_ref, v_ref, jnp.asarray(steps, jnp.int32)))  # fmt: skip


def held(rows: Any, n_rows: int) -> Any:
    """``rows`` (..., n, k) held at their last row to ``n_rows`` rows along the second-to-last
    axis (a cycle's references padded for a longer batch: nothing reads past ``cycle_steps``)."""
    pad = [(0, 0)] * (rows.ndim - 2) + [(0, n_rows - rows.shape[-2]), (0, 0)]
    return (np if isinstance(rows, np.ndarray) else jnp).pad(rows, pad, mode="edge")


# [-] of stroke: a cycle's first control step moves its reference about 1e-5 of stroke from its
# first pose; another cycle's first pose lies a large share of the stroke away
START_POSE_TOLERANCE = 0.01


def check_params(params: EnvParams) -> None:
    """A ValueError naming the field if the references and ``cycle_steps`` disagree (a cycle
    replaced without its length would read past its end, clamped, without a word), or the
    references start away from ``theta_guess``'s pose (another cycle's, without its start)."""
    rows = params.x_ref.shape[-2]
    if params.v_ref.shape != params.x_ref.shape:
        raise ValueError(f"v_ref: shape {params.v_ref.shape}, x_ref's is {params.x_ref.shape}")
    steps = np.asarray(params.cycle_steps)
    if np.any(steps < 1) or np.any(steps > rows):
        raise ValueError(f"cycle_steps: {steps.tolist()} must be in [1, {rows}], x_ref's rows; "
                         "set it with x_ref when replacing the cycle")  # fmt: skip
    lk = params.machine.linkage
    if np.ndim(params.theta_guess) == 1 and np.ndim(lk.cylinder_stroke) == 1:  # one machine
        # an episode from step 0 starts at theta_guess's pose, the cycle's first
        first = np.asarray(linkage.strokes(lk, params.theta_guess))
        gap = np.max(np.abs(np.asarray(params.x_ref)[..., 0, :] - first) / lk.cylinder_stroke)
        if gap > START_POSE_TOLERANCE:
            raise ValueError(f"theta_guess: its pose is {gap:.3f} of stroke from x_ref[0]; "
                             "references of another cycle need that cycle's first pose "
                             "(the params of an env made with cycle=... hold both)")  # fmt: skip


def episode_machine(params: EnvParams, state: EnvState) -> MachineParams:
    """The machine with this episode's payload and oil temperature."""
    return eqx.tree_at(
        lambda m: (m.linkage.payload_mass, m.fluid.temperature),
        params.machine,
        (state.payload, state.temperature),
    )


def _reference(params: EnvParams, k: Array) -> tuple[Array, Array]:
    k = jnp.minimum(k, params.cycle_steps - 1)
    return params.x_ref[k], params.v_ref[k]


def _operator_suggestion(env: Excavator, params: EnvParams, op_state, strokes: Array, k: Array):
    x_target, v_target = _reference(params, k)
    return operator.update(params.operator, op_state, strokes, x_target, v_target, env.control_dt)


def _observation(
    params: EnvParams, machine: MachineParams, state: EnvState, out: dict[str, Array]
) -> Array:
    """The observation vector, entries as :data:`OBSERVATION_TABLE` lists them, from the
    plant's outputs ``out``."""
    stroke = machine.linkage.cylinder_stroke
    p_t, p_scale = machine.fluid.p_tank, params.pressure_scale
    n = params.cycle_steps
    refs = [_reference(params, state.step + d)[0] for d in (0, *PREVIEW)]
    obs = jnp.concatenate([
        2.0 * out["x"] / stroke - 1.0,
        out["v"] / params.velocity_scale,
        (out["p_a"] - p_t) / p_scale,
        (out["p_b"] - p_t) / p_scale,
        jnp.stack([out["p_pump"] - p_t, out["p_ls"] - p_t]) / p_scale,
        jnp.stack([out["alpha"], state.plant.speed / machine.drive.speed_nominal]),
        *[2.0 * r / stroke - 1.0 for r in refs],
        state.operator_spool,
        jnp.reshape(state.step / n, (1,)),
    ])  # fmt: skip
    assert obs.shape == (OBS_SIZE,), "OBSERVATION_TABLE and the observation disagree"
    return obs.clip(-OBS_BOUND, OBS_BOUND).astype(jnp.float32)


def standby_state(env: Excavator, machine: MachineParams, theta0: Array) -> Any:
    """The plant at its standby equilibrium at joint angles ``theta0`` [rad] (3,)
    (:func:`excavator_env.rollout.settle`), where the agent takes over: an EH pump idles under
    the ``pump_margin_pid`` law, as the benchmark's. Settled once per params, not per reset: a
    reset stays a fraction of a step. Compiled once per circuit, machine and step sizes, shared
    by every cycle and action mode (they do not enter it)."""
    return _standby(env.circuit_name, env.machine_name, env.control_dt, env.n_sub, machine, theta0)


@partial(jax.jit, static_argnums=(0, 1, 2, 3))
def _standby(
    circuit_name: str, machine_name: str, control_dt: float, n_sub: int,
    machine: MachineParams, theta0: Array,
) -> Any:  # fmt: skip
    eh = circuit_name == "electro_hydraulic"
    pump_law = pump_margin if eh else None
    pump_params = pump_margin.default_params(machine, machine_name) if eh else None
    return settle(
        get_circuit(circuit_name), machine, theta0, control_dt, n_sub, pump_law, pump_params
    )


def reset(env: Excavator, key: Array, params: EnvParams) -> tuple[Array, EnvState]:
    """See :meth:`Excavator.reset`."""
    rnd, machine = params.randomisation, params.machine
    k_offset, k_noise, k_payload, k_temp = jax.random.split(key, 4)
    start = jax.random.randint(k_offset, (), 0, rnd.start_offset + 1)
    stroke = machine.linkage.cylinder_stroke
    noise = rnd.start_noise * stroke * jax.random.normal(k_noise, (3,))
    # the reference's pose at the start of step ``start``: the cycle's first pose, as the
    # benchmark's rollout starts, or where the reference stood at the end of the step before
    first_pose = linkage.strokes(machine.linkage, params.theta_guess)
    start_pose = jnp.where(start == 0, first_pose, _reference(params, start - 1)[0])
    x0 = jnp.clip(start_pose + noise, 0.0, stroke)
    payload = rnd.payload_max * jax.random.uniform(k_payload)
    temperature = machine.fluid.temperature + rnd.temperature_range * jax.random.uniform(
        k_temp, minval=-1.0, maxval=1.0
    )
    theta0 = linkage.angles_from_strokes(machine.linkage, x0, params.theta_guess)
    blank = EnvState(
        plant=None, operator=operator.init(params.operator), operator_spool=jnp.zeros(3),
        step=start.astype(jnp.int32), ledger=ledger_init(), payload=payload,
        temperature=jnp.asarray(temperature),
    )  # fmt: skip
    machine_now = episode_machine(params, blank)
    # strongly typed leaves: a weakly typed one (the speed, from a Python float) would change
    # type after one step, and a jitted loop carrying the state would compile twice
    plant = jax.tree.map(lambda x: jnp.asarray(x, jnp.result_type(x)),
                         with_front(params.standby,
                                    env.circuit.initial_state(machine_now, theta0)))  # fmt: skip
    out = env.circuit.outputs(machine_now, plant)
    spool, op_state = _operator_suggestion(env, params, blank.operator, out["x"], blank.step)
    state = eqx.tree_at(
        lambda s: (s.plant, s.operator, s.operator_spool),
        blank,
        (plant, op_state, spool),
        is_leaf=lambda x: x is None,
    )
    return _observation(params, machine_now, state, out), state


def command(env: Excavator, params: EnvParams, state: EnvState, action: Array):
    """Plant command from the action: spools from the action or the operator, pump entry mapped
    to displacement [0, 1] (EH) or drive speed [min, max] (open centre)."""
    action = jnp.clip(action, -1.0, 1.0)
    drive = params.machine.drive
    if env.action_mode == "pump":
        pump, spool = action[0], state.operator_spool
    elif env.action_mode == "pump_valves":
        pump, spool = action[0], action[1:]
    else:
        pump, spool = None, action
    speed = jnp.asarray(drive.speed_nominal)
    circuit = env.circuit
    if pump is None:
        return circuit.Command(spool=spool, speed=speed)
    fraction = 0.5 * (pump + 1.0)
    if env.circuit_name == "electro_hydraulic":
        return circuit.Command(spool=spool, speed=speed, displacement=fraction)
    return circuit.Command(
        spool=spool, speed=drive.speed_min + fraction * (drive.speed_max - drive.speed_min)
    )


def speed_fraction(drive: Any, speed: Any) -> Any:
    """[-] where drive speed ``speed`` [rad/s] lies in the drive's commanded range, 0 at
    ``speed_min`` and 1 at ``speed_max``: the inverse of :func:`command`'s map of the pump entry
    (entry ``2 fraction - 1``)."""
    return (speed - drive.speed_min) / (drive.speed_max - drive.speed_min)


def step(
    env: Excavator, key: Array, state: EnvState, action: Array, params: EnvParams
) -> tuple[Array, EnvState, Array, Array, Array, StepInfo]:
    """See :meth:`Excavator.step`. ``key`` is unused: the plant is deterministic."""
    del key
    machine = episode_machine(params, state)
    plant_command = command(env, params, state, action)
    plant, energies = hold_substeps(
        env.circuit, machine, state.plant, plant_command, env.sim_dt, env.n_sub
    )
    ledger = ledger_add(state.ledger, energies)
    out = env.circuit.outputs(machine, plant)
    strokes = out["x"]
    stroke = machine.linkage.cylinder_stroke
    error = (strokes - _reference(params, state.step)[0]) / stroke
    next_step = state.step + 1
    spool, op_state = _operator_suggestion(env, params, state.operator, strokes, next_step)
    state = eqx.tree_at(
        lambda s: (s.plant, s.operator, s.operator_spool, s.step, s.ledger),
        state,
        (plant, op_state, spool, next_step, ledger),
    )
    terminated = jnp.any(jnp.abs(error) > LOST_TRACK)
    steps_left = params.cycle_steps - next_step + 1  # this step's and those after it
    terms = reward_terms(params.reward, energies, error, terminated, steps_left)
    reward = sum(terms.values())
    truncated = next_step >= params.cycle_steps
    info = StepInfo(
        ledger_step=energies,
        ledger=ledger.total,
        reward_terms=terms,
        residual=ledger.total["residual"],
    )
    obs = _observation(params, machine, state, out)
    return obs, state, reward, terminated, truncated, info
