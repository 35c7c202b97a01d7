"""The declared calibration vector of a machine: what seed 004 leaves open, and nothing else.

Parameters (physical meaning, bounds): drive speed (seed 004 gives none), PAV spring margin (the
seed tuned its PAV table to measurements without publishing it), the pump's viscous drag
coefficient (the seed used a datasheet curve not reproduced in the paper), and one scale on all
hoses' local loss coefficients (the seed used Kauranne et al.'s values, not given).
"""

from typing import NamedTuple

import equinox as eqx
import numpy as np
from jax import Array

from excavator_env.params.sets.jcb_micro import MPA, RPM
from excavator_env.params.types import MachineParams


class CalibrationParameter(NamedTuple):
    name: str
    unit: str
    lower: float
    upper: float


CALIBRATION_VECTOR = (
    # lower bound: the cycles need at most 80 % of the pump flow at the relief setting (10 l/min
    # peak demand, 12.5 l/min delivered at 12 MPa after slip)
    CalibrationParameter("drive.speed_nominal", "rad/s", 1135.0 * RPM, 3000.0 * RPM),
    CalibrationParameter("pav.margin", "Pa", 0.3 * MPA, 2.5 * MPA),
    CalibrationParameter("pump.viscous_coefficient", "-", 1.0e4, 1.0e6),
    CalibrationParameter("lines.zeta_scale", "-", 0.2, 10.0),
)


def apply_vector(base: MachineParams, vector: Array, reference_zeta_scale: float) -> MachineParams:
    """Machine params with the calibration vector applied (jit- and vmap-able in ``vector``)."""
    scale = vector[3] / reference_zeta_scale
    lines = base.lines
    return eqx.tree_at(
        lambda p: (
            p.drive.speed_nominal,
            p.pav.margin,
            p.pump.viscous_coefficient,
            p.lines.pump_line.zeta,
            p.lines.work_lines_a.zeta,
            p.lines.work_lines_b.zeta,
            p.lines.return_line.zeta,
        ),
        base,
        (
            vector[0],
            vector[1],
            vector[2],
            lines.pump_line.zeta * scale,
            lines.work_lines_a.zeta * scale,
            lines.work_lines_b.zeta * scale,
            lines.return_line.zeta * scale,
        ),
    )


def bounds() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the vector."""
    return (
        np.array([p.lower for p in CALIBRATION_VECTOR]),
        np.array([p.upper for p in CALIBRATION_VECTOR]),
    )
