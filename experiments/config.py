"""Typed, validated run configuration: one YAML file plus ``--set dotted.key=value`` overrides.

Sections (all optional, defaults below): ``machine`` (name and parameter overrides by dotted path
into the machine's parameter tree, SI units), ``circuit``, ``strategy``, ``cycle``,
``integrator`` (``control_dt``, ``sim_dt``), ``operator`` (gains), ``reward`` (weights per
ledger key and tracking, as the environment's ``reward`` kwarg), ``seed``. Unknown keys, wrong
types and impossible values are errors that name the key.

:class:`BenchmarkConfig` is the benchmark's file: lists of machines, strategies, cycles and
seeds over the same integrator, operator and reward sections.
"""

import dataclasses
import math
import typing
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from excavator_env.envs.core import DEFAULT_CONTROL_DT, DEFAULT_SIM_DT
from excavator_env.integrate import n_substeps
from excavator_env.params.types import BenchParams, MachineParams

STRICT = ConfigDict(extra="forbid", frozen=True)
# dotted parameter paths that may be zero or negative (geometry in body frames, external loads)
SIGNED_PREFIXES = ("linkage.",)
NON_NEGATIVE = ("linkage.payload_mass", "pump.slip_coefficient", "cylinders.leak_")


class MachineSection(BaseModel):
    """Which machine, and overrides of its parameters by dotted path (SI units)."""

    model_config = STRICT
    name: str = "jcb_micro"
    params: dict[str, float | list[float]] = Field(default_factory=dict)


class IntegratorSection(BaseModel):
    """Control interval and physics step [s]; ``control_dt / sim_dt`` must be an integer."""

    model_config = STRICT
    control_dt: float = Field(DEFAULT_CONTROL_DT, gt=0.0, le=1.0)
    sim_dt: float = Field(DEFAULT_SIM_DT, gt=0.0, le=1.0)

    @model_validator(mode="after")
    def _integer_substeps(self) -> "IntegratorSection":
        n_substeps(self.control_dt, self.sim_dt)
        return self


class OperatorSection(BaseModel):
    """Operator gains; ``null`` keeps the machine's defaults."""

    model_config = STRICT
    gain: float | None = Field(None, gt=0.0)  # [1/m]
    integral_gain: float | None = Field(None, ge=0.0)  # [1/(m s)]


# the feedback gains of each pump law that ``controller.gain_scale`` multiplies
GAIN_FIELDS = {"controllers.pump_margin": ("kp", "ki", "kd"),
               "controllers.flow_matching": ("limiter_gain",)}  # fmt: skip


def law_scalar_fields(law: Any) -> list[str]:
    """The scalar (``float``) fields of a pump law's params, from ``default_params``' return
    type."""
    params_type = typing.get_type_hints(law.default_params)["return"]
    hints = typing.get_type_hints(params_type)
    return [f.name for f in dataclasses.fields(params_type) if hints[f.name] is float]


class ControllerSection(BaseModel):
    """The strategy's pump law (:class:`controllers.pump_margin.MarginPidParams` of
    ``pump_margin_pid``, ``flow_matching``'s): its scalar parameters by field name (SI units)
    and a factor on its feedback gains (:data:`GAIN_FIELDS`); the defaults keep the law as
    designed."""

    model_config = STRICT
    params: dict[str, float] = Field(default_factory=dict)
    gain_scale: float = Field(1.0, gt=0.0)  # [-]

    @field_validator("params")
    @classmethod
    def _finite_non_negative(cls, values: dict[str, float]) -> dict[str, float]:
        for name, value in values.items():
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"controller.params.{name}: must be finite and >= 0, got {value}")
        return values


class RewardSection(BaseModel):
    """Reward weights per ledger key and of tracking (``excavator_env.envs.core.reward_weights``
    gives the defaults: 1 for every loss, 0 elsewhere; tracking 1)."""

    model_config = STRICT
    weights: dict[str, float] = Field(default_factory=dict)
    tracking: float = Field(1.0, ge=0.0)

    @model_validator(mode="after")
    def _ledger_keys(self) -> "RewardSection":
        from excavator_env.envs.core import reward_weights

        reward_weights(self.model_dump())
        return self


class RunConfig(BaseModel):
    """Everything that defines a simulation run."""

    model_config = STRICT
    machine: MachineSection = MachineSection()
    circuit: str = "open_centre"  # default: the strategy's circuit, else open_centre
    strategy: str = "fixed_pump_open_centre"  # default: the circuit's default strategy
    cycle: str = "jcmas_digging"
    integrator: IntegratorSection = IntegratorSection()
    operator: OperatorSection = OperatorSection()
    reward: RewardSection = RewardSection()
    controller: ControllerSection = ControllerSection()
    seed: int = 0

    @field_validator("circuit", "strategy", "cycle")
    @classmethod
    def _known(cls, value: str, info: Any) -> str:
        from baselines import STRATEGIES
        from excavator_env.circuits import CIRCUITS
        from excavator_env.cycles import CYCLES

        known = {"circuit": CIRCUITS, "strategy": STRATEGIES, "cycle": CYCLES}[info.field_name]
        if value not in known:
            raise ValueError(f"unknown {info.field_name} {value!r}; known: {sorted(known)}")
        return value

    @model_validator(mode="before")
    @classmethod
    def _default_circuit_and_strategy(cls, data: Any) -> Any:
        """A strategy names its circuit; a circuit alone gets its default strategy."""
        from baselines import DEFAULT_STRATEGY, STRATEGIES

        if not isinstance(data, dict):
            return data
        data = dict(data)
        strategy, circuit = data.get("strategy"), data.get("circuit")
        if circuit is None:
            known = isinstance(strategy, str) and strategy in STRATEGIES
            data["circuit"] = STRATEGIES[strategy].circuit if known else "open_centre"
        if strategy is None and data["circuit"] in DEFAULT_STRATEGY:
            data["strategy"] = DEFAULT_STRATEGY[data["circuit"]]
        return data

    @model_validator(mode="after")
    def _strategy_matches_circuit(self) -> "RunConfig":
        from baselines import STRATEGIES

        wanted = STRATEGIES[self.strategy].circuit
        if wanted != self.circuit:
            raise ValueError(
                f"strategy {self.strategy!r} runs on circuit {wanted!r}, not {self.circuit!r}"
            )
        return self

    @model_validator(mode="after")
    def _controller_names_the_pump_law(self) -> "RunConfig":
        """``controller`` sets fields the strategy's pump law has, and none its tuned constant
        sets."""
        from baselines import STRATEGIES

        section, strategy = self.controller, STRATEGIES[self.strategy]
        if section == ControllerSection():
            return self
        law = strategy.pump_law
        if law is None:
            with_law = sorted(n for n, s in STRATEGIES.items() if s.pump_law)
            raise ValueError(f"controller: strategy {self.strategy!r} has no pump law; strategies "
                             f"with one: {with_law}")  # fmt: skip
        fields = law_scalar_fields(law)
        for name in section.params:
            if name not in fields:
                raise ValueError(f"controller.params.{name}: not a scalar parameter of "
                                 f"{law.__name__}; known: {fields}")  # fmt: skip
        tuned = {setting.key.removeprefix("pump_law.") for setting in strategy.tuned}
        for name in sorted(tuned & set(section.params)):
            raise ValueError(f"controller.params.{name}: strategy {self.strategy!r} sets it "
                             "from its tuned constant")  # fmt: skip
        if "gain_scale" in tuned and section.gain_scale != 1.0:
            raise ValueError(f"controller.gain_scale: strategy {self.strategy!r} sets it from "
                             "its tuned constant")  # fmt: skip
        if section.gain_scale != 1.0 and not GAIN_FIELDS.get(law.__name__):
            raise ValueError(f"controller.gain_scale: {law.__name__} has no feedback gains")
        return self

    @model_validator(mode="after")
    def _learned_runs_a_tracking_cycle(self) -> "RunConfig":
        """A learned policy or an oracle drives the env, which runs the tracking cycles, with no
        overrides of the machine it was made on."""
        from baselines import STRATEGIES
        from excavator_env.cycles import CYCLE_KINDS

        kind = STRATEGIES[self.strategy].kind
        if kind not in ("learned", "oracle"):
            return self
        if CYCLE_KINDS[self.cycle] != "tracking":
            tracking = sorted(c for c, kind in CYCLE_KINDS.items() if kind == "tracking")
            raise ValueError(f"strategy {self.strategy!r} is {kind}; it runs the tracking cycles "
                             f"{tracking}, not {self.cycle!r}")  # fmt: skip
        if self.machine.params:
            raise ValueError(f"machine.params: strategy {self.strategy!r} is {kind}, made on "
                             f"{self.machine.name!r} as it is; no overrides")  # fmt: skip
        return self

    @model_validator(mode="after")
    def _cycle_fits_machine(self) -> "RunConfig":
        """Rig cycles run on test rigs (their LS regulator only), the others on excavators."""
        from excavator_env.cycles import CYCLE_KINDS
        from excavator_env.params import MACHINES, RIGS

        name = self.machine.name
        if name not in MACHINES and name not in RIGS:
            raise ValueError(
                f"machine: unknown machine {name!r}; known: {sorted([*MACHINES, *RIGS])}"
            )
        rig_cycle = CYCLE_KINDS[self.cycle] == "rig"
        if rig_cycle and name not in RIGS:
            raise ValueError(
                f"cycle {self.cycle!r} is a test-rig cycle; machine {name!r} is an excavator "
                f"(rigs: {sorted(RIGS)})"
            )
        if not rig_cycle and name in RIGS:
            rig_cycles = sorted(c for c, kind in CYCLE_KINDS.items() if kind == "rig")
            raise ValueError(
                f"machine {name!r} is a test rig without a front; its cycles: {rig_cycles}, "
                f"not {self.cycle!r}"
            )
        if name in RIGS and self.circuit != "load_sensing":
            raise ValueError(
                f"circuit {self.circuit!r}: the rig cycles set the LS regulator's margin, so a rig "
                "runs only circuit 'load_sensing'"
            )
        return self


class BenchmarkConfig(BaseModel):
    """Every strategy (and the bound) x machine x cycle x seed of a benchmark run."""

    model_config = STRICT
    machines: list[str] = Field(default_factory=lambda: ["jcb_micro", "casoli_9t"], min_length=1)
    strategies: list[str] = Field(
        default_factory=lambda: [
            "fixed_pump_open_centre", "classic_load_sensing", "pump_margin_pid", "flow_matching",
            "tuned_drive_speed", "tuned_load_sensing", "tuned_pump_margin_pid", "learned_pump",
            "learned_pump_valves", "learned_drive_speed", "oracle_pump", "oracle_pump_valves",
            "oracle_drive_speed", "ideal_bound",
        ],
        min_length=1,
    )  # fmt: skip
    cycles: list[str] = Field(
        default_factory=lambda: ["jcmas_digging", "jcmas_levelling"], min_length=1
    )
    integrator: IntegratorSection = IntegratorSection()
    operator: OperatorSection = OperatorSection()
    reward: RewardSection = RewardSection()
    seeds: list[int] = Field(default_factory=lambda: [0], min_length=1)

    @field_validator("machines", "strategies", "cycles", "seeds")
    @classmethod
    def _known_and_unique(cls, values: list, info: Any) -> list:
        from baselines import BOUND, STRATEGIES
        from excavator_env.cycles import CYCLE_KINDS
        from excavator_env.params import MACHINES

        if len(set(values)) != len(values):
            raise ValueError(f"{info.field_name}: listed twice in {values}")
        tracking = sorted(c for c, kind in CYCLE_KINDS.items() if kind == "tracking")
        known = {
            "machines": sorted(MACHINES),
            "strategies": [*STRATEGIES, BOUND],
            "cycles": tracking,  # the operator and the bound need a reference motion
        }.get(info.field_name)
        for value in values if known is not None else ():
            if value not in known:
                raise ValueError(f"{info.field_name}: unknown {value!r}; known: {known}")
        return values

    def runs(self) -> list[RunConfig]:
        """The simulated runs (every strategy but the bound), machine-major."""
        from baselines import STRATEGIES

        shared = {
            "integrator": self.integrator, "operator": self.operator, "reward": self.reward,
        }  # fmt: skip
        return [
            RunConfig(
                machine=MachineSection(name=machine),
                strategy=strategy,
                cycle=cycle,
                seed=seed,
                circuit=STRATEGIES[strategy].circuit,
                **shared,
            )
            for machine in self.machines
            for strategy in self.strategies
            if strategy in STRATEGIES
            for cycle in self.cycles
            for seed in self.seeds
        ]


def _dotted_keys(dotted: str) -> list[str]:
    keys = dotted.split(".")
    if len(keys) > 2 and keys[0] == "machine" and keys[1] == "params":
        keys = [*keys[:2], ".".join(keys[2:])]
    return keys


def get_dotted(tree: dict, dotted: str) -> Any:
    """``tree[a][b][c]`` for ``dotted = 'a.b.c'``, as :func:`set_dotted` sets it."""
    node: Any = tree
    for key in _dotted_keys(dotted):
        node = node[key]
    return node


def set_dotted(tree: dict, dotted: str, value: Any) -> None:
    """Set ``tree[a][b][c] = value`` for ``dotted = 'a.b.c'``; ``machine.params`` takes the rest."""
    keys = _dotted_keys(dotted)
    node = tree
    for key in keys[:-1]:
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise ValueError(f"--set {dotted}: {key!r} is not a section")
    node[keys[-1]] = value


def load_config(
    path: str | None,
    overrides: list[str],
    model: type[BaseModel] = RunConfig,
    base: dict | None = None,
) -> Any:
    """Read ``path`` (YAML, optional; else ``base``), apply ``key=value`` overrides, validate
    as ``model``."""
    raw: dict = dict(base or {})
    if path:
        with open(path) as fh:
            raw = yaml.safe_load(fh) or {}
        if not isinstance(raw, dict):
            raise ValueError(f"config {path}: the top level must be a mapping")
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"--set {item!r}: expected dotted.key=value")
        key, text = item.split("=", 1)
        set_dotted(raw, key.strip(), yaml.safe_load(text))
    return model.model_validate(raw)


def _leaf(params: MachineParams, dotted: str) -> Any:
    node: Any = params
    for key in dotted.split("."):
        if not isinstance(node, eqx.Module) or not hasattr(node, key):
            raise ValueError(f"machine.params.{dotted}: no such parameter")
        node = getattr(node, key)
    if isinstance(node, eqx.Module):
        raise ValueError(f"machine.params.{dotted}: is a group, name one of its fields")
    return node


def apply_overrides(params: MachineParams, overrides: dict[str, Any]) -> MachineParams:
    """Replace parameters by dotted path, checking shape and physical range."""
    for dotted, value in overrides.items():
        old = _leaf(params, dotted)
        new = np.asarray(value, dtype=float)
        if new.shape != np.shape(old):
            raise ValueError(
                f"machine.params.{dotted}: shape {new.shape} given, {np.shape(old)} expected"
            )
        if not np.all(np.isfinite(new)):
            raise ValueError(f"machine.params.{dotted}: must be finite")
        if not dotted.startswith(SIGNED_PREFIXES) or dotted.startswith(NON_NEGATIVE):
            allow_zero = dotted.startswith(NON_NEGATIVE)
            if np.any(new < 0.0) or (not allow_zero and np.any(new == 0.0)):
                bound = ">= 0" if allow_zero else "> 0"
                raise ValueError(f"machine.params.{dotted}: must be {bound}, got {value}")
        replacement = (
            float(new) if np.ndim(old) == 0 and isinstance(old, float) else jnp.asarray(new)
        )
        params = eqx.tree_at(lambda p, d=dotted: _leaf(p, d), params, replacement)
    check_machine(params)
    return params


def check_machine(params: MachineParams | BenchParams) -> None:
    """Impossible combinations (a rod wider than its bore, a non-positive volume) as errors."""
    if isinstance(params, BenchParams):
        return
    cyl = params.cylinders
    if np.any(np.asarray(cyl.rod) >= np.asarray(cyl.bore)):
        raise ValueError("machine.params.cylinders.rod: must be smaller than cylinders.bore")
    for name in ("dead_volume_a", "dead_volume_b"):
        if np.any(np.asarray(getattr(cyl, name)) <= 0.0):
            raise ValueError(f"machine.params.cylinders.{name}: volumes must be > 0")
    for line in ("pump_line", "work_lines_a", "work_lines_b", "return_line"):
        for name in ("diameter", "length"):
            if np.any(np.asarray(getattr(getattr(params.lines, line), name)) <= 0.0):
                raise ValueError(f"machine.params.lines.{line}.{name}: must be > 0")
    if not math.isfinite(params.lines.pump_gallery_volume) or params.lines.pump_gallery_volume <= 0:
        raise ValueError("machine.params.lines.pump_gallery_volume: must be > 0")


def dump_config(config: BaseModel) -> str:
    """The resolved config as YAML text (what ``config.resolved.yaml`` holds)."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=True)
