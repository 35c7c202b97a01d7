"""The declared calibration vector of a machine: what seed 004 leaves open, and nothing else.

Each parameter has a physical meaning, a unit, bounds and a setter that writes it into the
machine's params (jit- and vmap-able). Seed 004 gives none of them:

* drive speed: the seed's motor speed is not published;
* PAV spring margin: the seed tuned its PAV table to measurements without publishing it;
* the pump's viscous drag coefficient: the seed used a datasheet power
  curve not reproduced in the paper;
* the work-line hose lengths (one scale): the seed gives no hose data;
* how far the spools' tank edges lead their inlet edges: the seed's edge tables are not published;
* the oil temperature: not given; it sets viscosity, so hose and pump losses.
"""

from collections.abc import Callable
from typing import NamedTuple

import equinox as eqx
import numpy as np
from jax import Array
from jax import numpy as jnp

from excavator_env.params.sets.jcb_micro import MPA, WORK_LINE_LENGTHS
from excavator_env.params.types import MachineParams

Setter = Callable[[MachineParams, Array], MachineParams]


class CalibrationParameter(NamedTuple):
    name: str  # dotted key in the params tree (and in ``jcb_micro.CALIBRATED``)
    unit: str
    lower: float
    upper: float
    setter: Setter  # writes the value into the params tree


def _set(
    where: Callable[[MachineParams], Array],
) -> Callable[[MachineParams, Array], MachineParams]:
    return lambda params, value: eqx.tree_at(where, params, value)


def _set_work_length_scale(params: MachineParams, value: Array) -> MachineParams:
    lengths = jnp.asarray(WORK_LINE_LENGTHS) * value
    return eqx.tree_at(
        lambda p: (p.lines.work_lines_a.length, p.lines.work_lines_b.length),
        params,
        (lengths, lengths),
    )


def _set_lead(params: MachineParams, value: Array) -> MachineParams:
    lead = jnp.full_like(params.spools.meter_out_lead, value)
    return eqx.tree_at(lambda p: p.spools.meter_out_lead, params, lead)


CALIBRATION_VECTOR = (
    # lower bound: the smallest spool (5.3 l/min at 1 MPa, seed 004 Table 2) passes the cycles'
    # 5.5 l/min per section fully open at this margin; upper: PVG 32 open-centre modules [estimate]
    CalibrationParameter("pav.margin", "Pa", 1.08 * MPA, 2.5 * MPA, _set(lambda p: p.pav.margin)),
    CalibrationParameter(
        "pump.viscous_coefficient", "-", 1.0e4, 1.0e6, _set(lambda p: p.pump.viscous_coefficient)
    ),
    # bounds: half to twice the estimated routing lengths from the valve along the front
    CalibrationParameter("lines.work_length_scale", "-", 0.5, 2.0, _set_work_length_scale),
    # bounds: from equal edges to tank edges that lead by all but 0.02 of the 0.12 overlap, so
    # that a centred spool still seals and holds its load
    CalibrationParameter("spools.meter_out_lead", "-", 0.0, 0.10, _set_lead),
    # bounds: a cold start at 20 C to the 60 C of a machine at work
    CalibrationParameter(
        "fluid.temperature", "K", 293.15, 333.15, _set(lambda p: p.fluid.temperature)
    ),
)


def apply_vector(base: MachineParams, vector: Array) -> MachineParams:
    """Machine params with the calibration vector (shape ``(len(CALIBRATION_VECTOR),)``) applied."""
    params = base
    for i, parameter in enumerate(CALIBRATION_VECTOR):
        params = parameter.setter(params, vector[i])
    return params


def bounds() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the vector."""
    return (
        np.array([p.lower for p in CALIBRATION_VECTOR]),
        np.array([p.upper for p in CALIBRATION_VECTOR]),
    )
