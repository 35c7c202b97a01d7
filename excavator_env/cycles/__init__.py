"""Duty cycles, in three kinds:

* ``tracking``: reference strokes the operator follows (the JCMAS cycles, any machine);
* ``open_loop``: spool commands played as given (``casoli_table3``, any machine; no tracking);
* ``rig``: spool commands and load pressures of a valve-block test rig (``bench_*``).
"""

from excavator_env.cycles.bench import BENCH_CYCLES, BenchCycle, get_bench_cycle
from excavator_env.cycles.casoli import SPOOL_CYCLES, SpoolCycle
from excavator_env.cycles.jcmas import WAYPOINTS, Cycle, Waypoint, get_cycle

CYCLE_KINDS = {
    **dict.fromkeys(WAYPOINTS, "tracking"),
    **dict.fromkeys(SPOOL_CYCLES, "open_loop"),
    **dict.fromkeys(BENCH_CYCLES, "rig"),
}
CYCLES = tuple(CYCLE_KINDS)

__all__ = [
    "BENCH_CYCLES", "CYCLES", "CYCLE_KINDS", "SPOOL_CYCLES", "BenchCycle", "Cycle", "SpoolCycle",
    "Waypoint", "get_bench_cycle", "get_cycle",
]  # fmt: skip
