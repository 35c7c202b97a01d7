"""The typed sweep config of ``excavator-gym sweep`` and its expansion into trials.

A sweep names a base config (``base.kind``: ``run``, one simulated cycle as ``simulate`` and the
benchmark run it, or ``train``, an ``excavator-gym train`` run), the axes (dotted keys of that
config, each a grid or a random distribution), the seeds and the metrics to keep:

.. code-block:: yaml

    base: {kind: run, config: ../pump_margin_pid.yaml, set: {cycle: jcmas_digging}}
    axes:
      controller.params.margin: {grid: [1.3e6, 1.5e6, 2.0e6]}
      machine.params.fluid.temperature: {uniform: [313.0, 333.0]}
    samples: 1        # draws of the random axes per grid point (Ray Tune's num_samples)
    seeds: [0]
    metrics: [energy_J.input, tracking.rms_share_of_stroke]

``axes`` may be left out of a sweep over two or more seeds. The trials are the grid's product
(axes in order), times ``samples`` draws of the random axes (``random_seed`` seeds them), times
``seeds``: the same list on every backend. Unknown keys, an axis key the base config does not
have, an empty grid and an unknown metric are errors that name the key, raised before anything
runs; so is any trial whose config does not validate.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
from typing import Any, Literal, get_args, get_origin

import numpy as np
import yaml
from pydantic import BaseModel, Field, ValidationError, field_validator, model_validator

from excavator_env.energy import LEDGER_KEYS, SHARE_KEYS
from experiments.config import STRICT, RunConfig, get_dotted, load_config, set_dotted
from experiments.train_config import TrainConfig

BASE_MODELS: dict[str, type[BaseModel]] = {"run": RunConfig, "train": TrainConfig}
SEED_KEY = {"run": "seed", "train": "train.seed"}  # where a trial's seed goes
# what a trial's record holds (schema excavator-gym/result/v1, for runs and training alike)
METRICS = (
    *(f"energy_J.{k}" for k in LEDGER_KEYS),
    *(f"share_of_input.{k}" for k in SHARE_KEYS),
    "tracking.rms_share_of_stroke", "tracking.max_share_of_stroke", "tracking.rms_m",
    "tracking.max_m", "episode_return", "duration_s",
)  # fmt: skip


class Axis(BaseModel):
    """One axis: exactly one of ``grid`` (values), ``choice`` (drawn uniformly from values),
    ``uniform`` or ``loguniform`` ([low, high])."""

    model_config = STRICT
    grid: list[Any] | None = None
    choice: list[Any] | None = None
    uniform: tuple[float, float] | None = None
    loguniform: tuple[float, float] | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Axis:
        given = [
            k for k in ("grid", "choice", "uniform", "loguniform") if getattr(self, k) is not None
        ]
        if len(given) != 1:
            raise ValueError(f"give exactly one of grid, choice, uniform, loguniform; got {given}")
        values = self.grid if self.grid is not None else self.choice
        if values is not None and not values:
            raise ValueError(f"{given[0]}: empty; list at least one value")
        bounds = self.uniform or self.loguniform
        if bounds is not None:
            low, high = bounds
            if not (np.isfinite(low) and np.isfinite(high) and low < high):
                raise ValueError(f"{given[0]}: needs finite low < high, got {list(bounds)}")
            if self.loguniform is not None and low <= 0.0:
                raise ValueError(f"loguniform: needs low > 0, got {low}")
        return self

    @property
    def is_grid(self) -> bool:
        return self.grid is not None

    def draw(self, rng: np.random.Generator) -> Any:
        """One value of a random axis."""
        if self.choice is not None:
            return self.choice[int(rng.integers(len(self.choice)))]
        if self.uniform is not None:
            return float(rng.uniform(*self.uniform))
        low, high = self.loguniform
        return float(np.exp(rng.uniform(np.log(low), np.log(high))))


class BaseSection(BaseModel):
    """The config every trial starts from: a file (relative to the sweep file) and overrides."""

    model_config = STRICT
    kind: Literal["run", "train"]
    config: str | None = None
    set: dict[str, Any] = Field(default_factory=dict)


class AshaSection(BaseModel):
    """Ray Tune's ASHA scheduler on a ``train`` sweep's evaluations (Ray backend only)."""

    model_config = STRICT
    metric: str = "energy_J.input"
    mode: Literal["min", "max"] = "min"
    grace_evaluations: int = Field(1, gt=0)  # evaluations before a trial may be stopped
    reduction_factor: float = Field(2.0, gt=1.0)


class SweepConfig(BaseModel):
    """A sweep: base config, axes, draws, seeds and metrics."""

    model_config = STRICT
    base: BaseSection
    axes: dict[str, Axis] = Field(default_factory=dict)
    samples: int = Field(1, gt=0)
    seeds: list[int] = Field(default_factory=lambda: [0], min_length=1)
    random_seed: int = Field(0, ge=0)
    metrics: list[str] = Field(min_length=1)
    asha: AshaSection | None = None

    @field_validator("seeds")
    @classmethod
    def _unique_seeds(cls, seeds: list[int]) -> list[int]:
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"seeds: listed twice in {seeds}")
        return seeds

    @model_validator(mode="after")
    def _varies_something(self) -> SweepConfig:
        if not self.axes and len(self.seeds) < 2:
            raise ValueError("axes: empty; name at least one axis, or at least two seeds")
        return self

    @field_validator("metrics")
    @classmethod
    def _known_metrics(cls, metrics: list[str]) -> list[str]:
        for name in metrics:
            if name not in METRICS:
                raise ValueError(f"metrics: unknown {name!r}; known: {list(METRICS)}")
        return metrics

    @model_validator(mode="after")
    def _asha_on_training(self) -> SweepConfig:
        if self.asha is not None:
            if self.base.kind != "train":
                raise ValueError("asha: schedules training evaluations; base.kind must be train")
            if self.asha.metric not in METRICS:
                raise ValueError(
                    f"asha.metric: unknown {self.asha.metric!r}; known: {list(METRICS)}"
                )
        return self


class Trial(BaseModel):
    """One trial: its id, the axis values and seed it was given, and its resolved config."""

    model_config = STRICT
    id: str
    axes: dict[str, Any]
    seed: int
    config: dict[str, Any]

    def validated(self, kind: str) -> BaseModel:
        return BASE_MODELS[kind].model_validate(self.config)


def _models(annotation: Any) -> list[type[BaseModel]]:
    """The config sections an annotation allows (one, or a union's members)."""
    return [a for a in (annotation, *get_args(annotation))
            if isinstance(a, type) and issubclass(a, BaseModel)]  # fmt: skip


def check_key(model: type[BaseModel], dotted: str, where: str = "axes") -> None:
    """An error naming ``dotted`` (under ``where``) unless it is a field path of ``model``; a free
    mapping (machine and controller params, reward weights) takes any key there, which the
    trial's validation then checks."""
    sections = [model]
    keys = dotted.split(".")
    for depth, key in enumerate(keys):
        parent = ".".join(keys[:depth]) or "the base config"
        if not sections:
            raise ValueError(f"{where}: {dotted!r}: {parent!r} is not a section")
        fields = {name: f for section in sections for name, f in section.model_fields.items()}
        if key not in fields:
            raise ValueError(f"{where}: {dotted!r}: no key {key!r} in {parent}; "
                             f"known: {sorted(fields)}")  # fmt: skip
        annotation = fields[key].annotation
        if get_origin(annotation) is dict:
            if depth == len(keys) - 1:
                raise ValueError(f"{where}: {dotted!r} is a mapping; name one of its entries")
            return
        sections = _models(annotation)
    if sections:
        known = sorted({name for section in sections for name in section.model_fields})
        raise ValueError(f"{where}: {dotted!r} is a section; name one of its keys: {known}")


def load_sweep(path: str, overrides: list[str]) -> tuple[SweepConfig, dict[str, Any]]:
    """The sweep file with ``--set`` overrides, and its base config as a mapping (the file it
    names, relative to the sweep file, with ``base.set`` applied), validated."""
    sweep = load_config(path, overrides, SweepConfig)
    base: dict[str, Any] = {}
    if sweep.base.config is not None:
        file = os.path.join(os.path.dirname(os.path.abspath(path)), sweep.base.config)
        if not os.path.isfile(file):
            raise ValueError(f"base.config: no file {file}")
        with open(file) as fh:
            base = yaml.safe_load(fh) or {}
    model = BASE_MODELS[sweep.base.kind]
    for key, value in sweep.base.set.items():
        check_key(model, key, "base.set")
        set_dotted(base, key, value)
    for key in sweep.axes:
        check_key(model, key)
    try:
        resolved = model.model_validate(base).model_dump(mode="json")
    except ValidationError as err:
        raise ValueError(f"base: the base config does not validate: {err}") from err
    return sweep, resolved


def expand(sweep: SweepConfig, base: dict[str, Any]) -> list[Trial]:
    """Every trial of the sweep (grid x draws x seeds), each config validated (a run's machine
    overrides too)."""
    from experiments.simulate import build_machine

    grid = {k: a.grid for k, a in sweep.axes.items() if a.is_grid}
    drawn = {k: a for k, a in sweep.axes.items() if not a.is_grid}
    rng = np.random.default_rng(sweep.random_seed)
    model = BASE_MODELS[sweep.base.kind]
    trials = []
    for point in itertools.product(*grid.values()):
        for _ in range(sweep.samples):
            values = dict(zip(grid, point, strict=True))
            values.update({k: a.draw(rng) for k, a in drawn.items()})
            values = {k: values[k] for k in sweep.axes}  # the axes' order
            for seed in sweep.seeds:
                raw = json.loads(json.dumps(base))
                for key, value in values.items():
                    set_dotted(raw, key, value)
                set_dotted(raw, SEED_KEY[sweep.base.kind], seed)
                name = f"trial_{len(trials):04d}"
                try:
                    validated = model.model_validate(raw)
                    if sweep.base.kind == "run":  # the machine's parameter paths and ranges
                        build_machine(validated)
                except (ValidationError, ValueError) as err:
                    raise ValueError(f"{name} ({values}, seed {seed}): {err}") from err
                config = validated.model_dump(mode="json")
                # each axis's value as the config holds it (YAML's "1.0e6" is a string)
                values = {k: get_dotted(config, k) for k in values}
                trials.append(Trial(id=name, axes=values, seed=seed, config=config))
    return trials


def sweep_sha(sweep: SweepConfig, base: dict[str, Any]) -> str:
    """SHA-256 of the resolved sweep and base config: a run directory holds one sweep."""
    text = yaml.safe_dump({"sweep": sweep.model_dump(mode="json"), "base": base}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()
