"""Registry of named machine parameter sets (name -> factory), like PyBaMM's parameter sets."""

from collections.abc import Callable

from excavator_env.params.sets import jcb_micro
from excavator_env.params.types import MachineParams

MACHINES: dict[str, Callable[[], MachineParams]] = {"jcb_micro": jcb_micro.parameters}


def get_machine(name: str) -> MachineParams:
    """Parameter set of machine ``name``; a clear error names the known machines otherwise."""
    if name not in MACHINES:
        raise ValueError(f"machine: unknown machine {name!r}; known: {sorted(MACHINES)}")
    return MACHINES[name]()
