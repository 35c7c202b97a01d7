"""Registry of named parameter sets (name -> factory), like PyBaMM's parameter sets.

``MACHINES`` are excavators (a front on every circuit); ``RIGS`` are valve-block test rigs with
loads imposed by relief valves, which run only the rig cycles.
"""

from collections.abc import Callable

from excavator_env.params.sets import bench_two_sections, casoli_9t, jcb_micro
from excavator_env.params.types import BenchParams, MachineParams

MACHINES: dict[str, Callable[[], MachineParams]] = {
    "jcb_micro": jcb_micro.parameters,
    "casoli_9t": casoli_9t.parameters,
}
RIGS: dict[str, Callable[[], BenchParams]] = {"bench_two_sections": bench_two_sections.parameters}


def get_machine(name: str) -> MachineParams | BenchParams:
    """Parameter set of machine or rig ``name``; a clear error names the known ones otherwise."""
    factory = MACHINES.get(name) or RIGS.get(name)
    if factory is None:
        known = sorted([*MACHINES, *RIGS])
        raise ValueError(f"machine: unknown machine {name!r}; known: {known}")
    return factory()
