"""Tuned constants: the best constant settings of a baseline, under the tracking budget.

A tuned constant is the simple alternative a learned law must beat on the same channel (issue
14): the baseline's own law with its settings moved to the values that spend the least input on
``jcmas_digging`` while the operator still tracks within :data:`TRACKING_BUDGET`. Most move one
setting; ``tuned_pump_margin_pid`` moves two, the PID's set point and a scale on its feedback
gains, because the ``pid_margin_gains`` sweep showed the gains matter as much as the set point
(docs/sweeps.md), and a learned pump law is free in both. It is tuned on
digging only and replayed unchanged on levelling. The values are data,
``baselines/tuned_constants.json``, written by ``experiments/tune_constants.py``, which records
the plant fingerprint they were tuned on (:func:`excavator_env.fingerprint.code_fingerprint`).

The operator and the cycle stay those of the machine as built: only the tuned setting moves, so
the comparison holds the person at the levers fixed.
"""

import json
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import NamedTuple

import equinox as eqx
from jax import Array
from jax import numpy as jnp

from controllers import pump_margin
from controllers.pump_margin_design import OPERATING_POINTS, linearise, margins
from excavator_env.fingerprint import code_fingerprint
from excavator_env.params import get_machine
from excavator_env.params.types import MachineParams

MPA = 1.0e6  # [Pa]
TUNED_FILE = Path(__file__).parent / "tuned_constants.json"
TUNED_SCHEMA = "excavator-gym/tuned-constants/v2"  # v2: every setting of a constant
TUNED_ON = "jcmas_digging"  # levelling is never tuned on


class TrackingBudget(NamedTuple):
    """Worst-actuator stroke error allowed to every tuned, learned and oracle row (issue 14)."""

    rms_share_of_stroke: float
    max_share_of_stroke: float


# tighter than DESIGN.md's 3 % / 10 % acceptance for the baselines, so that a saving cannot come
# from letting the operator fall behind the cycle
TRACKING_BUDGET = TrackingBudget(rms_share_of_stroke=0.02, max_share_of_stroke=0.08)


def within_budget(tracking: dict, budget: TrackingBudget = TRACKING_BUDGET) -> bool:
    """Whether a result record's ``tracking`` (worst actuator, shares of stroke) is within."""
    return (
        tracking["rms_share_of_stroke"] <= budget.rms_share_of_stroke
        and tracking["max_share_of_stroke"] <= budget.max_share_of_stroke
    )


SETTING_KEYS = ("ls.regulator.margin", "pump_law.margin", "pump_law.gain_scale", "drive.speed")
# the PID's feedback gains that ``pump_law.gain_scale`` multiplies
PID_GAINS = ("kp", "ki", "kd")


class Controls(NamedTuple):
    """What one tracking run is driven by: the plant's params, the pump law's params and the
    drive speed command [rad/s]. A tuned setting replaces one of them."""

    machine: MachineParams
    pump_params: object
    speed: Array


@dataclass(frozen=True)
class Range:
    """[unit of the setting] the physical range searched, with its source."""

    lower: float
    upper: float
    source: str


@dataclass(frozen=True, eq=False)  # hashed by identity: a static argument of the tuning program
class TunedSetting:
    """One setting of a baseline that a tuned constant moves.

    ``key`` names it (``ls.regulator.margin``: the LS pump's FC spring; ``pump_law.margin``:
    the PID's set point; ``pump_law.gain_scale``: a factor on the PID's ``kp``, ``ki`` and
    ``kd`` as given; ``drive.speed``: the open-centre drive speed command), ``unit`` its SI
    unit, ``range_of`` the range searched on a machine (by name).
    """

    key: str
    unit: str
    range_of: Callable[[str], Range]

    def read(self, controls: Controls) -> float:
        """The setting's value in ``controls`` (the baseline's own, before tuning)."""
        if self.key == "ls.regulator.margin":
            return float(controls.machine.ls.regulator.margin)
        if self.key == "pump_law.margin":
            return float(controls.pump_params.margin)
        if self.key == "pump_law.gain_scale":
            return 1.0  # a scale on the gains ``controls`` carries: the baseline's own is 1
        if self.key == "drive.speed":
            return float(controls.speed)
        raise ValueError(f"tuned setting {self.key!r}: expected one of {sorted(SETTING_KEYS)}")

    def apply(self, controls: Controls, value: float | Array) -> Controls:
        """``controls`` with this setting at ``value`` (traceable: the tuning script vmaps it; a
        Python float keeps the leaf's type, so the benchmark reuses the baseline's program)."""
        if self.key == "ls.regulator.margin":
            machine = eqx.tree_at(lambda m: m.ls.regulator.margin, controls.machine, value)
            return controls._replace(machine=machine)
        if self.key == "pump_law.margin":
            pump_params = eqx.tree_at(lambda p: p.margin, controls.pump_params, value)
            return controls._replace(pump_params=pump_params)
        if self.key == "pump_law.gain_scale":
            gains = tuple(value * getattr(controls.pump_params, g) for g in PID_GAINS)
            pump_params = eqx.tree_at(
                lambda p: tuple(getattr(p, g) for g in PID_GAINS), controls.pump_params, gains
            )
            return controls._replace(pump_params=pump_params)
        if self.key == "drive.speed":
            return controls._replace(speed=jnp.asarray(value))
        raise ValueError(f"tuned setting {self.key!r}: expected one of {sorted(SETTING_KEYS)}")


_LS_SPRING = (
    "[estimate] a hydromechanical FC spring is reset by its adjusting screw around the seeds' "
    "15-20 bar margin (physics.md's parameter table, [S:000, S:001]): from 1.0 MPa to 3.0 MPa"
)
_PID_SET_POINT = (
    "[estimate] a software set point: from 0.5 MPa, where tracking has long collapsed (issue 14 "
    "measured the cliff at 1.2-1.3 MPa on jcb_micro), to 3.0 MPa, above the seeds' 2 MPa"
)


_GAIN_FLOOR = 0.5  # [-] half the designed gains: the margin loop's crossover halves
DESIGN_CONTROL_DT = 0.02  # [s] the control interval the PID's gains were designed at


@cache
def design_linearisations(machine_name: str) -> tuple:
    """The PID's margin loop linearised at each of the design's operating points
    (:data:`controllers.pump_margin_design.OPERATING_POINTS`); the gains do not enter them."""
    machine = get_machine(machine_name)
    return tuple(linearise(machine, point) for point in OPERATING_POINTS)


@cache
def _stable_gain_range(machine_name: str) -> Range:
    """From half the designed PID gains to the scale at which the linearised margin loop loses
    stability at its worst operating point: a uniform scale on kp, ki and kd scales the loop,
    so that limit is 10^(GM / 20) of the designed gains' least gain margin GM."""
    params = pump_margin.default_params(get_machine(machine_name), machine_name)
    least_db = min(
        margins(lin, params, DESIGN_CONTROL_DT).gain_db
        for lin in design_linearisations(machine_name)
    )
    return Range(
        _GAIN_FLOOR, float(10.0 ** (least_db / 20.0)),
        f"[estimate] from half the designed gains (the margin loop's crossover halves) to the "
        f"linearised loop's stability limit, 10^(GM/20) of the designed gains' least gain margin "
        f"GM = {least_db:.2f} dB over controllers/pump_margin_design.OPERATING_POINTS at "
        f"{DESIGN_CONTROL_DT} s: above it the margin loop is unstable at that operating point",
    )  # fmt: skip


def _drive_range(machine_name: str) -> Range:
    """The machine's own drive range, read where each end is sourced."""
    drive = get_machine(machine_name).drive
    return Range(
        float(drive.speed_min), float(drive.speed_max),
        f"the drive's range, drive.speed_min to speed_max (params/sets/{machine_name}.py, each "
        "end with its source: jcb_micro's electric motor [estimate; S:004], casoli_9t's engine "
        "[S:002, S:001])",
    )  # fmt: skip


# the settings of the three tuned constants, with their ranges per machine
LS_MARGIN = TunedSetting(
    key="ls.regulator.margin", unit="Pa",
    range_of=lambda _machine: Range(1.0 * MPA, 3.0 * MPA, _LS_SPRING),
)  # fmt: skip
PID_MARGIN = TunedSetting(
    key="pump_law.margin", unit="Pa",
    range_of=lambda _machine: Range(0.5 * MPA, 3.0 * MPA, _PID_SET_POINT),
)  # fmt: skip
PID_GAIN_SCALE = TunedSetting(key="pump_law.gain_scale", unit="-", range_of=_stable_gain_range)
DRIVE_SPEED = TunedSetting(key="drive.speed", unit="rad/s", range_of=_drive_range)


class TunedConstant(NamedTuple):
    """A shipped tuned constant and what it was tuned on; its settings in the strategy's order."""

    fingerprint: str  # the plant it was tuned on
    values: dict[str, float]  # [unit of each setting] every setting's value, by key
    on_bound: dict[str, str | None]  # the end of its range each setting sits on, by key

    @property
    def value(self) -> float:
        """[unit of the first setting] the first setting's value."""
        return next(iter(self.values.values()))

    @property
    def on_floor(self) -> bool:
        """Whether the first setting is its range's lower end: the hardware allows no less."""
        return next(iter(self.on_bound.values())) == "lower"

    def apply(self, settings: tuple[TunedSetting, ...], controls: Controls) -> Controls:
        """``controls`` with every one of ``settings`` at its tuned value."""
        for setting in settings:
            controls = setting.apply(controls, self.values[setting.key])
        return controls


@cache
def _shipped(path: Path) -> dict:
    """The tuned-constants file at ``path``, read once per process and checked for its schema."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError as err:
        raise FileNotFoundError(
            f"{path}: no tuned constants; run experiments/tune_constants.py --out {path}"
        ) from err
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from err
    if data.get("schema") != TUNED_SCHEMA:
        raise ValueError(f"{path}: schema {data.get('schema')!r}, expected {TUNED_SCHEMA!r}")
    return data


def _entry(strategy: str, machine_name: str, path: Path) -> dict:
    try:
        return _shipped(path)["strategies"][strategy][machine_name]
    except KeyError as err:
        raise KeyError(
            f"{path}: no tuned value of {strategy!r} on {machine_name!r}; rerun "
            "experiments/tune_constants.py"
        ) from err


def load_tuned(strategy: str, machine_name: str, path: Path = TUNED_FILE) -> TunedConstant:
    """The shipped tuned value of ``strategy`` on ``machine_name``; a clear error when the file,
    the strategy or the machine is missing or the file is not a tuned-constants file."""
    entry = _entry(strategy, machine_name, path)
    fingerprint = _shipped(path)["fingerprint"]
    if fingerprint != _current_fingerprint():
        warnings.warn(
            f"{path}: tuned on plant {fingerprint}, this plant is "
            f"{_current_fingerprint()}; rerun experiments/tune_constants.py --out {path}",
            stacklevel=2,
        )
    values = {item["key"]: float(item["value"]) for item in entry["settings"]}
    on_bound = {item["key"]: item["on_bound"] for item in entry["settings"]}
    return TunedConstant(fingerprint, values, on_bound)


def load_family(strategy: str, machine_name: str, path: Path = TUNED_FILE) -> list[dict]:
    """The family of constants over ``strategy``'s first setting on ``machine_name``, any other
    setting at its tuned value: rows of ``value``, ``input_J``, ``rms_share_of_stroke`` and
    ``max_share_of_stroke``, by value."""
    entry = _entry(strategy, machine_name, path)
    others = {item["key"]: item["value"] for item in entry["settings"][1:]}
    return [r for r in entry["family"]
            if all(r["values"][k] == v for k, v in others.items())]  # fmt: skip


@cache
def _current_fingerprint() -> str:
    return code_fingerprint()
