"""``casoli_table3``: the open-loop spool cycle of seed 002, Table 3 ("Duty cycle - control
signals to valve block"), as physics.md section 1.12 reconstructs it.

Spool commands in fractions of full opening, > 0 extends (boom up, arm in, bucket curl):

| actuator | 0-5 s | 5-10 s | 10-15 s | 15-20 s |
|---|---|---|---|---|
| boom | 0 -> -0.8 (ramp) | 0 | 0 -> +0.8 (ramp) | 0 |
| arm | 0 | +1.0 -> +0.2 (ramp) | 0 -> -0.8 (ramp) | 0 |
| bucket | 0 | +1.0 | 0 | 0 -> -0.2 (ramp) |

The bucket's 15-20 s entry is printed "0-20" without the "(ramp)" tag the other ramps carry
[physics.md: U]; it is read as a ramp like the others. The seed gives no start pose: the front
starts with the boom raised, the arm out and the bucket open (fractions of stroke below), so that
every move has room; the bucket curl of 5-10 s still reaches its end stop on both machines, as an
operator holding the lever against a full bucket does. Open loop: there is no reference stroke
and a run reports no tracking.
"""

from dataclasses import dataclass

import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.params.types import MachineParams
from excavator_env.plant import linkage

START_STROKE = (0.85, 0.10, 0.15)  # [-] boom raised, arm out, bucket open [estimate]
PERIOD = 5.0  # [s] length of each column of Table 3


@dataclass(frozen=True)
class SpoolCycle:
    """Open-loop spool commands sampled at ``control_dt``, shape ``(n_steps, 3)``."""

    name: str
    control_dt: float  # [s]
    spool: np.ndarray  # [-] in [-1, 1]
    start_stroke: tuple[float, float, float]  # [-] fractions of each cylinder's stroke

    @property
    def duration(self) -> float:
        """[s] cycle length."""
        return self.spool.shape[0] * self.control_dt

    @property
    def n_steps(self) -> int:
        return int(self.spool.shape[0])

    def start_angles(self, params: MachineParams) -> jax.Array:
        """[rad] joint angles of the start pose on a machine."""
        lk = params.linkage
        stroke = jnp.asarray(self.start_stroke) * lk.cylinder_stroke
        # the branch of the usual working range: boom up, arm folded under it, bucket open
        return linkage.angles_from_strokes(lk, stroke, jnp.array([0.5, -1.5, -1.0]))


def _ramp(t: np.ndarray, window: int, start: float, end: float) -> np.ndarray:
    """``start -> end`` linearly over Table 3's column ``window`` (0-based), zero outside."""
    u = t / PERIOD - window
    return np.where((u > 0.0) & (u <= 1.0), start + (end - start) * u, 0.0)


def table3(control_dt: float) -> SpoolCycle:
    """Seed 002 Table 3 sampled at the end of each control interval."""
    t = (np.arange(round(4 * PERIOD / control_dt)) + 1) * control_dt
    boom = _ramp(t, 0, 0.0, -0.8) + _ramp(t, 2, 0.0, 0.8)
    arm = _ramp(t, 1, 1.0, 0.2) + _ramp(t, 2, 0.0, -0.8)
    bucket = _ramp(t, 1, 1.0, 1.0) + _ramp(t, 3, 0.0, -0.2)
    return SpoolCycle("casoli_table3", control_dt, np.stack([boom, arm, bucket], 1), START_STROKE)


SPOOL_CYCLES = {"casoli_table3": table3}
