"""JCMAS-style free-space cycles (digging-and-loading, levelling), scaled as seed 004 did.

A cycle is a list of bucket-tip waypoints (position and bucket angle) in the base frame.
Inverse kinematics turns each waypoint into joint angles and then cylinder strokes; strokes are
joined by smooth trapezoidal segments that start and stop at rest. Seed 004 scaled JCMAS H020
to loading height 1.2 m, digging depth 0.75 m, levelling length 1.7 m, no swing; it gives no
timing. Each segment here is timed so that the cycle's peak flow demand stays at most 80 % of
the pumps' flow and each section's under what its spool passes at 1 MPa (docs/cycles.md,
checked by tests/test_cycles.py).
"""

from collections.abc import Callable
from dataclasses import dataclass

import jax
import numpy as np

from excavator_env.params.types import LinkageParams, MachineParams
from excavator_env.plant import linkage


@dataclass(frozen=True)
class Waypoint:
    """A bucket pose: tip ``(x, y)`` [m] in the base frame and bucket angle [rad]."""

    x: float  # [m]
    y: float  # [m]
    bucket_angle: float  # [rad] absolute angle of the bucket's pin-to-tip line


@dataclass(frozen=True)
class Cycle:
    """Reference strokes sampled at ``control_dt``; shapes ``(n_steps, 3)``."""

    name: str
    control_dt: float  # [s]
    x_ref: np.ndarray  # [m] strokes from fully retracted
    v_ref: np.ndarray  # [m/s]
    waypoints: tuple[Waypoint, ...]

    @property
    def duration(self) -> float:
        """[s] cycle length."""
        return self.x_ref.shape[0] * self.control_dt

    @property
    def n_steps(self) -> int:
        """Number of control intervals."""
        return int(self.x_ref.shape[0])


def inverse_kinematics(lk: LinkageParams, wp: Waypoint) -> np.ndarray:
    """Joint angles [rad] that put the bucket tip at the waypoint (arm folded below the boom)."""
    tip_local = np.asarray(lk.bucket_tip)
    c, s = np.cos(wp.bucket_angle), np.sin(wp.bucket_angle)
    pin_l = np.array([wp.x, wp.y]) - np.array([[c, -s], [s, c]]) @ tip_local
    l1, l2 = float(lk.boom_length), float(lk.arm_length)
    d2 = float(pin_l @ pin_l)
    cos_elbow = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= cos_elbow <= 1.0:
        raise ValueError(f"waypoint {wp} is out of reach")
    theta2 = -np.arccos(cos_elbow)
    theta1 = np.arctan2(pin_l[1], pin_l[0]) - np.arctan2(
        l2 * np.sin(theta2), l1 + l2 * np.cos(theta2)
    )
    return np.array([theta1, theta2, wp.bucket_angle - theta1 - theta2])


RAMP_FRACTION = 0.2  # [-] share of a segment spent accelerating (and again decelerating)


def _trapezoid(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smooth trapezoidal profile over ``s`` in [0, 1]: position fraction and its derivative.

    The velocity rises with a smoothstep over the first ``RAMP_FRACTION`` of the segment, holds,
    and falls symmetrically: the constant-speed moves of a skilled operator, with a peak only
    ``1 / (1 - RAMP_FRACTION)`` times the mean flow (a minimum-jerk segment's is 1.875).
    """
    r = RAMP_FRACTION
    u_in, u_out = np.clip(s / r, 0.0, 1.0), np.clip((1.0 - s) / r, 0.0, 1.0)
    area_in = r * (u_in**3 - 0.5 * u_in**4)
    area_out = r * (u_out**3 - 0.5 * u_out**4)
    position = np.where(
        s < r, area_in, np.where(s > 1.0 - r, (1.0 - r) - area_out, 0.5 * r + (s - r))
    )
    speed = np.minimum(3 * u_in**2 - 2 * u_in**3, 3 * u_out**2 - 2 * u_out**3)
    return position / (1.0 - r), speed / (1.0 - r)


@dataclass(frozen=True)
class TimingRule:
    """How fast a cycle moves: every segment's peak flow demand is one design flow.

    A skilled JCMAS operator moves at a steady speed; here each segment lasts long enough that
    its peak total flow demand is ``supply_flow`` and no section's exceeds ``section_flow``.
    """

    supply_flow: float  # [m^3/s] peak total demand of a segment
    section_flow: float  # [m^3/s] peak demand of any one section
    min_duration: float  # [s] shortest segment
    dwell: float  # [s] pause at each waypoint (dumping, setting the bucket down)


def segment_durations(params: MachineParams, knots: np.ndarray, rule: TimingRule) -> np.ndarray:
    """[s] duration of each segment between stroke knots (n_waypoints, 3) under ``rule``."""
    cyl = params.cylinders
    delta = np.diff(knots, axis=0)
    volume = np.where(delta > 0, np.asarray(cyl.area_a) * delta, -np.asarray(cyl.area_b) * delta)
    peak_factor = 1.0 / (1.0 - RAMP_FRACTION)  # peak over mean flow of a trapezoidal segment
    by_supply = peak_factor * volume.sum(axis=1) / rule.supply_flow
    by_section = peak_factor * volume.max(axis=1) / rule.section_flow
    return np.maximum(np.maximum(by_supply, by_section), rule.min_duration)


def build_cycle(
    name: str,
    params: MachineParams,
    waypoints: tuple[Waypoint, ...],
    rule: TimingRule,
    control_dt: float,
) -> Cycle:
    """Sample the stroke references of a waypoint list at ``control_dt``."""
    lk = params.linkage
    strokes_at = jax.jit(lambda th: linkage.strokes(lk, th))
    poses = np.array([np.asarray(strokes_at(inverse_kinematics(lk, wp))) for wp in waypoints])
    stroke = np.asarray(lk.cylinder_stroke)
    if np.any(poses < 0.0) or np.any(poses > stroke):
        raise ValueError(f"cycle {name}: a waypoint needs a stroke outside the cylinders' range")
    # each pose is held for a dwell, then the segment to the next pose follows
    knots = np.repeat(poses, 2, axis=0)[1:]
    moves = segment_durations(params, poses, rule)
    durations = np.empty(len(knots) - 1)
    durations[0::2] = moves
    durations[1::2] = rule.dwell
    times = np.concatenate([[0.0], np.cumsum(durations)])
    n_steps = round(times[-1] / control_dt)
    t = (np.arange(n_steps) + 1) * control_dt  # reference at the end of each control interval
    seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    span = np.maximum(times[seg + 1] - times[seg], control_dt)
    shape, slope = _trapezoid(np.clip((t - times[seg]) / span, 0.0, 1.0))
    delta = knots[seg + 1] - knots[seg]
    x_ref = knots[seg] + shape[:, None] * delta
    v_ref = slope[:, None] * delta / span[:, None]
    return Cycle(name, control_dt, x_ref, v_ref, tuple(waypoints))


def _digging(lk: LinkageParams) -> tuple[Waypoint, ...]:
    """Dig 0.75 m below ground, fill, lift to 1.2 m loading height, dump, return (no swing)."""
    g = lk.ground_y
    return (
        Waypoint(2.30, g + 0.25, -1.30),  # start: bucket open just above ground
        Waypoint(2.45, g - 0.75, -1.60),  # penetrate to digging depth
        Waypoint(1.80, g - 0.60, -2.20),  # drag in along the bottom, curling
        Waypoint(1.70, g - 0.30, -3.10),  # curl to fill the bucket
        Waypoint(2.20, g + 1.20, -3.00),  # lift to loading height
        Waypoint(2.40, g + 1.20, -1.20),  # dump
        Waypoint(2.30, g + 0.25, -1.30),  # return to start pose
    )


def _levelling(lk: LinkageParams) -> tuple[Waypoint, ...]:
    """Level 1.7 m along the ground: set down, draw in flat, lift off, reach out again."""
    g = lk.ground_y
    return (
        Waypoint(2.55, g + 0.30, -1.80),  # start: arm out, bucket above ground
        Waypoint(2.66, g + 0.05, -2.00),  # set the bucket edge on the ground
        Waypoint(1.81, g + 0.05, -2.05),  # draw in along the ground
        Waypoint(0.96, g + 0.05, -2.20),  # ... to the end of the 1.7 m levelling length
        Waypoint(1.20, g + 0.35, -2.40),  # lift off
        Waypoint(2.55, g + 0.30, -1.80),  # reach out to the start pose
    )


WAYPOINTS: dict[str, Callable[[LinkageParams], tuple[Waypoint, ...]]] = {
    "jcmas_digging": _digging,
    "jcmas_levelling": _levelling,
}
CYCLES = tuple(WAYPOINTS)

LPM = 1.0 / 60000.0  # [m^3/s] per l/min
# Timing of the jcb_micro cycles [estimate, documented in docs/cycles.md]: 10 l/min peak
# demand (80 % of 12.5 l/min, the least pump flow the calibration allows) and 4.4 l/min per
# section (80 % of the smallest Table 2 spool, 5.3 l/min at 1 MPa, seed 004).
MICRO_TIMING = TimingRule(
    supply_flow=10.0 * LPM, section_flow=4.4 * LPM, min_duration=1.5, dwell=0.5
)


def get_cycle(name: str, params: MachineParams, control_dt: float) -> Cycle:
    """The cycle ``name`` for a machine at a control rate; a clear error names known cycles."""
    if name not in WAYPOINTS:
        raise ValueError(f"cycle: unknown cycle {name!r}; known: {sorted(WAYPOINTS)}")
    return build_cycle(name, params, WAYPOINTS[name](params.linkage), MICRO_TIMING, control_dt)
