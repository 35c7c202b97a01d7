"""The typed, strict config of ``excavator-gym train`` (experiments/configs/train/*.yaml).

Sections: ``env`` (machine, circuit, cycle, ``action_mode``, step sizes, reward,
``randomisation`` with :class:`excavator_env.envs.core.RandomisationParams`' names, ``motions``:
random reference motions for a share of the training envs),
``algorithm`` (``name``: ``jax_ppo``, ``sb3_ppo`` or ``sb3_sac``, and its hyperparameters),
``train`` (``total_steps``, ``seed``, ``num_envs``, ``eval_every``). Unknown keys, wrong types,
unknown names, a mode the circuit does not take and non-positive counts are errors that name
the key, raised before anything is written.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, model_validator

from excavator_env.envs.core import RANDOMISATION_LIMITS
from experiments.config import STRICT, IntegratorSection, RewardSection


class RandomisationSection(BaseModel):
    """Per-episode randomness drawn from the reset key (all zero: the cycle as designed)."""

    model_config = STRICT
    start_offset: int = Field(0, ge=0)  # [control steps], below the cycle's length
    start_noise: float = Field(0.0, ge=0.0, le=RANDOMISATION_LIMITS["start_noise"][1])  # [-] std
    payload_max: float = Field(0.0, ge=0.0)  # [kg], up to the front's mass
    temperature_range: float = Field(
        0.0, ge=0.0, le=RANDOMISATION_LIMITS["temperature_range"][1]
    )  # [K]


class MotionsSection(BaseModel):
    """Random reference motions beside the cycle for a share of the training envs
    (:mod:`excavator_env.envs.motions`, ``jax_ppo`` only); share 0: every env on the cycle."""

    model_config = STRICT
    share: float = Field(0.0, ge=0.0, lt=1.0)  # [-] of the training envs, each on one motion
    count: int = Field(64, gt=0)  # motions in the bank, handed to those envs in turn
    pace_max: float = Field(2.0, ge=1.0, le=4.0)  # [-] a motion's flows / pace, pace in [1, this]
    move_probability: float = Field(0.6, gt=0.0, le=1.0)  # [-] per cylinder and pose
    seed: int = Field(0, ge=0)


class EnvSection(BaseModel):
    """The environment trained on (``excavator_env.envs.core.Excavator.make``'s arguments)."""

    model_config = STRICT
    machine: str = "jcb_micro"
    circuit: str = "open_centre"
    cycle: str = "jcmas_digging"
    action_mode: str = "pump"
    integrator: IntegratorSection = IntegratorSection()
    reward: RewardSection = RewardSection()
    randomisation: RandomisationSection = RandomisationSection()
    motions: MotionsSection = MotionsSection()

    @model_validator(mode="after")
    def _makes_an_env(self) -> EnvSection:
        from excavator_env.envs.core import Excavator

        Excavator.make(self.machine, self.circuit, self.cycle, self.action_mode,
                       self.integrator.control_dt, self.integrator.sim_dt)  # fmt: skip
        return self


class _PPO(BaseModel):
    """The hyperparameters both PPOs share (SB3's names)."""

    model_config = STRICT
    n_steps: int = Field(32, gt=0)  # [control steps] per env per iteration
    n_epochs: int = Field(4, gt=0)
    learning_rate: float = Field(3e-4, gt=0.0)
    gamma: float = Field(0.99, gt=0.0, le=1.0)
    gae_lambda: float = Field(0.95, ge=0.0, le=1.0)
    clip_range: float = Field(0.2, gt=0.0)
    ent_coef: float = Field(0.0, ge=0.0)
    vf_coef: float = Field(0.5, ge=0.0)
    max_grad_norm: float = Field(0.5, gt=0.0)
    hidden: list[Annotated[int, Field(gt=0)]] = Field(default_factory=lambda: [64, 64])
    activation: Literal["tanh", "relu"] = "tanh"
    log_std_init: float = -0.5


class ImitateSection(BaseModel):
    """A warm start from a teacher law (:mod:`experiments.trainers.imitation`)."""

    model_config = STRICT
    teacher: str  # a strategy with a pump law on the env's circuit, e.g. pump_margin_pid
    num_envs: int = Field(256, gt=0)  # teacher episodes run side by side
    n_steps: int = Field(600, gt=300)  # [control steps] each; > the return horizon (300)
    epochs: int = Field(20, gt=0)  # over the samples, in minibatches of 4,096
    # rounds of num_envs episodes driven by the fitted actor, labelled by the teacher (DAgger)
    dagger_rounds: int = Field(0, ge=0)


class JaxPPO(_PPO):
    """:class:`experiments.trainers.jax_ppo.PPOSettings` (less ``num_envs``, from ``train``)
    and an optional warm start (``imitate``)."""

    name: Literal["jax_ppo"]
    n_minibatches: int = Field(8, gt=0)
    reward_scale: float = Field(0.1, gt=0.0)  # [-] rewards times this for the value targets
    actor_sees_phase: bool = True  # False: the actor is blind to the cycle's phase (PPOSettings)
    imitate: ImitateSection | None = None


class SB3PPO(_PPO):
    """stable-baselines3 PPO's arguments; observations and rewards through ``VecNormalize``."""

    name: Literal["sb3_ppo"]
    batch_size: int = Field(4096, gt=0)


class SB3SAC(BaseModel):
    """stable-baselines3 SAC's arguments; observations and rewards through ``VecNormalize``."""

    model_config = STRICT
    name: Literal["sb3_sac"]
    learning_rate: float = Field(3e-4, gt=0.0)
    buffer_size: int = Field(300_000, gt=0)
    learning_starts: int = Field(2_000, ge=0)
    batch_size: int = Field(256, gt=0)
    tau: float = Field(0.005, gt=0.0, le=1.0)
    gamma: float = Field(0.99, gt=0.0, le=1.0)
    train_freq: int = Field(1, gt=0)
    gradient_steps: int = Field(1, gt=0)
    hidden: list[Annotated[int, Field(gt=0)]] = Field(default_factory=lambda: [64, 64])
    activation: Literal["tanh", "relu"] = "relu"


class TrainSection(BaseModel):
    """How long, from which seed, how many envs, and how often to evaluate [env steps]."""

    model_config = STRICT
    total_steps: int = Field(1_000_000, gt=0)
    seed: int = Field(0, ge=0)
    num_envs: int = Field(1024, gt=0)
    eval_every: int = Field(262_144, gt=0)


class TrainConfig(BaseModel):
    """Everything that defines a training run."""

    model_config = STRICT
    env: EnvSection = EnvSection()
    algorithm: Annotated[JaxPPO | SB3PPO | SB3SAC, Field(discriminator="name")] = JaxPPO(
        name="jax_ppo"
    )
    train: TrainSection = TrainSection()

    @model_validator(mode="after")
    def _motions_on_jax_ppo(self) -> TrainConfig:
        if self.env.motions.share > 0.0 and self.algorithm.name != "jax_ppo":
            raise ValueError(f"env.motions.share: random motions train with jax_ppo only, not "
                             f"{self.algorithm.name}; set it to 0")  # fmt: skip
        return self

    def env_kwargs(self) -> dict[str, Any]:
        """The Gymnasium env's keyword arguments."""
        e = self.env
        return {
            "machine": e.machine, "circuit": e.circuit, "cycle": e.cycle,
            "action_mode": e.action_mode, "reward": e.reward.model_dump(),
            "control_dt": e.integrator.control_dt, "sim_dt": e.integrator.sim_dt,
        }  # fmt: skip
