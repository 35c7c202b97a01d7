"""Typed parameter pytrees and the named, cited machine parameter sets."""

from excavator_env.params.sets import MACHINES, RIGS, get_machine
from excavator_env.params.types import ACTUATORS, MachineParams

__all__ = ["ACTUATORS", "MACHINES", "RIGS", "MachineParams", "get_machine"]
