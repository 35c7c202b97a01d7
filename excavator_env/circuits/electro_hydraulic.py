"""Electro-hydraulic pump on the flow-sharing block: the load-sensing hardware with the swash
angle set by a commanded displacement (``Command.displacement``) instead of the FC spool.

Same plant as :mod:`excavator_env.circuits.load_sensing`; its hydraulic pressure cut-off stays.
"""

from functools import partial

from excavator_env.circuits.load_sensing import (
    Command,
    initial_state,
    mechanical_energy,
    outputs,
    state_energies,
    stored_energy,
)
from excavator_env.circuits.load_sensing import rhs as _ls_rhs
from excavator_env.circuits.load_sensing import step as _ls_step

step = partial(_ls_step, regulator="eh")
rhs = partial(_ls_rhs, regulator="eh")

__all__ = [
    "Command", "initial_state", "mechanical_energy", "outputs", "rhs", "state_energies", "step",
    "stored_energy",
]  # fmt: skip
