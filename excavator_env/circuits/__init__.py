"""Circuits: components assembled into one plant with a step and a continuous right-hand side."""

from types import ModuleType

from excavator_env.circuits import electro_hydraulic, load_sensing, open_centre

CIRCUITS: dict[str, ModuleType] = {
    "open_centre": open_centre,
    "load_sensing": load_sensing,
    "electro_hydraulic": electro_hydraulic,
}


def get_circuit(name: str) -> ModuleType:
    """The circuit module ``name``; a clear error names the known circuits otherwise."""
    if name not in CIRCUITS:
        raise ValueError(f"circuit: unknown circuit {name!r}; known: {sorted(CIRCUITS)}")
    return CIRCUITS[name]
