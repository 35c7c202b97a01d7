"""Named strategies: a circuit plus the controllers that drive it (DESIGN.md section 5).

``kind`` says what a strategy is in a comparison: a ``baseline`` (the fixed names of DESIGN.md:
machines as they are built), a ``reference`` (a law that frames the comparison but is not a
product: :mod:`controllers.flow_matching`, and the tuned constants of :mod:`baselines.tuned`,
each a baseline with its settings at their best constants under the tracking budget), a
``learned`` policy (:mod:`baselines.learned`: a shipped checkpoint that drives the env's pump or
pump and valve channel, the operator's spool suggestion in its observation), an ``oracle``
(:mod:`baselines.oracle`: the best schedule of a channel found knowing the cycle). The
``ideal_bound`` is not simulated at all: it is computed from the cycle by
:mod:`baselines.ideal_bound` and reported with ``"kind": "bound"``.
"""

from dataclasses import dataclass
from types import ModuleType

from baselines.tuned import DRIVE_SPEED, LS_MARGIN, PID_GAIN_SCALE, PID_MARGIN, TunedSetting
from controllers import flow_matching, pump_margin


@dataclass(frozen=True)
class Strategy:
    """A named strategy: the circuit it runs on and how the pump is commanded."""

    name: str
    circuit: str
    kind: str  # "baseline", "reference", "learned" or "oracle"
    description: str
    pump_law: ModuleType | None = None  # init/update module that commands the displacement
    tuned: tuple[TunedSetting, ...] = ()  # the settings a tuned constant moves (baselines.tuned)
    tunes: str | None = None  # the baseline whose setting it moves
    action_mode: str | None = None  # a learned policy's or an oracle's env action mode
    against: tuple[str, ...] = ()  # the tuned constants on the same channel
    oracle: str | None = None  # the oracle of its channel: nothing on it may beat that


STRATEGIES: dict[str, Strategy] = {
    "fixed_pump_open_centre": Strategy(
        name="fixed_pump_open_centre",
        circuit="open_centre",
        kind="baseline",
        description="fixed pump at constant drive speed into the PVG 32 open-centre group with "
        "its PAV; the operator moves the spools",
    ),
    "classic_load_sensing": Strategy(
        name="classic_load_sensing",
        circuit="load_sensing",
        kind="baseline",
        description="hydromechanical LS pump (FC margin, PC cut-off) into the flow-sharing "
        "block; the operator moves the spools",
    ),
    "pump_margin_pid": Strategy(
        name="pump_margin_pid",
        circuit="electro_hydraulic",
        kind="baseline",
        description="electro-hydraulic pump whose displacement a PID sets from the measured "
        "margin (controllers/pump_margin.py); the operator moves the spools",
        pump_law=pump_margin,
    ),
    "flow_matching": Strategy(
        name="flow_matching",
        circuit="electro_hydraulic",
        kind="reference",
        description="electro-hydraulic pump commanded from the operator's flow demand, no margin "
        "loop, an over-supply limiter (controllers/flow_matching.py)",
        pump_law=flow_matching,
    ),
}


def _tuned(name: str, base: str, settings: tuple[TunedSetting, ...], what: str) -> Strategy:
    """The baseline ``base`` with ``settings`` (``what`` they are) at their tuned constants."""
    b = STRATEGIES[base]
    return Strategy(
        name=name, circuit=b.circuit, kind="reference",
        description=f"{base} with {what} at its best constant under the tracking budget, tuned "
        "on jcmas_digging (baselines/tuned.py)",
        pump_law=b.pump_law, tuned=settings, tunes=base,
    )  # fmt: skip


STRATEGIES |= {
    s.name: s
    for s in (
        _tuned("tuned_load_sensing", "classic_load_sensing", (LS_MARGIN,),
               "the LS pump's margin spring"),
        _tuned("tuned_pump_margin_pid", "pump_margin_pid", (PID_MARGIN, PID_GAIN_SCALE),
               "its margin set point and a scale on its feedback gains"),
        _tuned("tuned_drive_speed", "fixed_pump_open_centre", (DRIVE_SPEED,), "the drive speed"),
    )
}  # fmt: skip
STRATEGIES |= {
    "learned_pump": Strategy(
        name="learned_pump", circuit="electro_hydraulic", kind="learned",
        description="electro-hydraulic pump whose displacement a trained policy sets; the "
        "operator moves the spools (baselines/learned.py)",
        action_mode="pump", against=("tuned_pump_margin_pid",), oracle="oracle_pump",
    ),
    "learned_pump_valves": Strategy(
        name="learned_pump_valves", circuit="electro_hydraulic", kind="learned",
        description="electro-hydraulic pump and the three spools set by a trained policy that "
        "observes the operator's spool commands (baselines/learned.py)",
        action_mode="pump_valves", against=("tuned_pump_margin_pid", "tuned_load_sensing"),
        oracle="oracle_pump_valves",
    ),
    "learned_drive_speed": Strategy(
        name="learned_drive_speed", circuit="open_centre", kind="learned",
        description="fixed pump whose drive speed a trained policy sets, into the open-centre "
        "group; the operator moves the spools (baselines/learned.py)",
        action_mode="pump", against=("tuned_drive_speed",), oracle="oracle_drive_speed",
    ),
    "oracle_pump": Strategy(
        name="oracle_pump", circuit="electro_hydraulic", kind="oracle",
        description="the EH pump's displacement schedule of least input within the tracking "
        "budget, found knowing the cycle; the operator moves the spools (baselines/oracle.py)",
        action_mode="pump", against=("tuned_pump_margin_pid",),
    ),
    "oracle_pump_valves": Strategy(
        name="oracle_pump_valves", circuit="electro_hydraulic", kind="oracle",
        description="the EH pump's displacement schedule and spool gains on the operator's "
        "commands of least input within the budget, found knowing the cycle (baselines/oracle.py)",
        action_mode="pump_valves", against=("tuned_pump_margin_pid",),
    ),
    "oracle_drive_speed": Strategy(
        name="oracle_drive_speed", circuit="open_centre", kind="oracle",
        description="the open-centre drive-speed schedule of least input within the budget, "
        "found knowing the cycle; the operator moves the spools (baselines/oracle.py)",
        action_mode="pump", against=("tuned_drive_speed",),
    ),
}  # fmt: skip
ORACLES = tuple(name for name, s in STRATEGIES.items() if s.kind == "oracle")


def commands(strategy: str) -> frozenset[str]:
    """The channels a strategy commands beyond the operator: ``pump`` (displacement or drive
    speed) and ``valves`` (the spools). An oracle bounds every strategy on its circuit whose
    channels are among its own."""
    s = STRATEGIES[strategy]
    mode = s.action_mode or ("pump" if s.pump_law is not None or s.tuned else None)
    return frozenset({"pump": {"pump"}, "pump_valves": {"pump", "valves"}, None: set()}[mode])


LEARNED = tuple(name for name, s in STRATEGIES.items() if s.kind == "learned")
BASELINES = tuple(name for name, s in STRATEGIES.items() if s.kind == "baseline")
BOUND = "ideal_bound"  # lossless supply of each actuator's gross positive work
DEFAULT_STRATEGY = {
    "open_centre": "fixed_pump_open_centre",
    "load_sensing": "classic_load_sensing",
    "electro_hydraulic": "pump_margin_pid",
}
