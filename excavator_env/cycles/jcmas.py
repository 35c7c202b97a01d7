"""JCMAS-style free-space cycles (digging-and-loading, levelling), scaled as seed 004 did.

A cycle is a list of bucket-tip waypoints (position and bucket angle) in the base frame.
Inverse kinematics turns each waypoint into joint angles and then cylinder strokes; strokes are
joined by smooth trapezoidal segments that start and stop at rest. Seed 004 scaled JCMAS H020
to loading height 1.2 m, digging depth 0.75 m, levelling length 1.7 m, no swing; it gives no
timing. A larger machine scales every length by its ``duty.length_scale``. Each segment is timed
so that the cycle's peak flow demand stays at most 80 % of the smallest supply flow and each
section's under what its spool passes (docs/cycles.md, checked by tests/test_cycles.py).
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


def _smoothstep(u: np.ndarray) -> np.ndarray:
    """C1 ramp from 0 to 1 on ``u`` in [0, 1]; ``S(1 - u) = 1 - S(u)``, so ramps cross-fade."""
    u = np.clip(u, 0.0, 1.0)
    return 3.0 * u**2 - 2.0 * u**3


def _smoothstep_area(u: np.ndarray) -> np.ndarray:
    """Integral of :func:`_smoothstep` from 0 to ``u`` (``u`` clipped to [0, 1])."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 - 0.5 * u**4


def _segment(tau: np.ndarray, duration: float, ramp: float) -> tuple[np.ndarray, np.ndarray]:
    """Position fraction and its time derivative [1/s] of one segment at local time ``tau`` [s].

    The speed rises over ``ramp`` seconds with a smoothstep, holds, and falls over the last
    ``ramp`` seconds: the steady lever of a skilled operator. Zero before, one after the segment.
    """
    cruise = duration - ramp  # [s] distance / peak speed
    up, down = tau / ramp, (duration - tau) / ramp
    area = np.where(
        tau < duration - ramp,
        ramp * _smoothstep_area(up) + np.maximum(tau - ramp, 0.0),
        cruise - ramp * _smoothstep_area(down),
    )
    speed = np.where(tau < 0.5 * duration, _smoothstep(up), _smoothstep(down))
    inside = (tau > 0.0) & (tau < duration)
    position = np.where(tau <= 0.0, 0.0, np.where(tau >= duration, 1.0, area / cruise))
    return position, np.where(inside, speed / cruise, 0.0)


def segment_durations(params: MachineParams, knots: np.ndarray) -> np.ndarray:
    """[s] duration of each segment between stroke knots (n_waypoints, 3) under the machine's
    timing rule (:class:`~excavator_env.params.types.DutyCycleParams`)."""
    cyl, rule = params.cylinders, params.duty
    delta = np.diff(knots, axis=0)
    volume = np.where(delta > 0, np.asarray(cyl.area_a) * delta, -np.asarray(cyl.area_b) * delta)
    # a segment moves its volume at its peak flow for (duration - ramp) seconds
    cruise = np.maximum(
        volume.sum(axis=1) / rule.supply_flow, volume.max(axis=1) / rule.section_flow
    )
    return np.maximum(cruise + rule.ramp, max(rule.min_duration, 2.0 * rule.ramp))


def build_cycle(
    name: str,
    params: MachineParams,
    waypoints: tuple[Waypoint, ...],
    control_dt: float,
) -> Cycle:
    """Sample the stroke references of a waypoint list at ``control_dt``.

    Consecutive segments overlap by one ramp, so the strokes round each interior waypoint's
    corner (by a few millimetres) instead of stopping there.
    """
    lk = params.linkage
    strokes_at = jax.jit(lambda th: linkage.strokes(lk, th))
    poses = np.array([np.asarray(strokes_at(inverse_kinematics(lk, wp))) for wp in waypoints])
    stroke = np.asarray(lk.cylinder_stroke)
    if np.any(poses < 0.0) or np.any(poses > stroke):
        raise ValueError(f"cycle {name}: a waypoint needs a stroke outside the cylinders' range")
    rule = params.duty
    durations = segment_durations(params, poses)
    starts = np.concatenate([[0.0], np.cumsum(durations[:-1] - rule.ramp)])
    n_steps = round((starts[-1] + durations[-1] + rule.settle) / control_dt)
    t = (np.arange(n_steps) + 1) * control_dt  # reference at the end of each control interval
    x_ref = np.broadcast_to(poses[0], (n_steps, 3)).copy()
    v_ref = np.zeros((n_steps, 3))
    for start, duration, delta in zip(starts, durations, np.diff(poses, axis=0), strict=True):
        shape, slope = _segment(t - start, duration, rule.ramp)
        x_ref += shape[:, None] * delta
        v_ref += slope[:, None] * delta
    if np.any(x_ref < 0.0) or np.any(x_ref > stroke):
        raise ValueError(f"cycle {name}: a blended corner leaves the cylinders' range")
    return Cycle(name, control_dt, x_ref, v_ref, tuple(waypoints))


def _scaled(lk: LinkageParams, scale: float, poses: tuple[tuple[float, float, float], ...]):
    """Waypoints from micro-class poses ``(x, height above ground, bucket angle)`` [m, m, rad],
    their lengths times ``scale``."""
    return tuple(Waypoint(scale * x, lk.ground_y + scale * h, angle) for x, h, angle in poses)


def _digging(lk: LinkageParams, scale: float) -> tuple[Waypoint, ...]:
    """Dig 0.75 m below ground, fill, lift to 1.2 m loading height, dump, return (no swing)."""
    return _scaled(lk, scale, (
        (2.30, 0.25, -1.30),  # start: bucket open just above ground
        (2.45, -0.75, -1.60),  # penetrate to digging depth
        (1.80, -0.60, -2.20),  # drag in along the bottom, curling
        (1.70, -0.30, -3.10),  # curl to fill the bucket
        (2.20, 1.20, -3.00),  # lift to loading height
        (2.40, 1.20, -1.20),  # dump
        (2.30, 0.25, -1.30),  # return to start pose
    ))  # fmt: skip


def _levelling(lk: LinkageParams, scale: float) -> tuple[Waypoint, ...]:
    """Level 1.7 m along the ground: set down, draw in flat, lift off, reach out again."""
    return _scaled(lk, scale, (
        (2.55, 0.30, -1.80),  # start: arm out, bucket above ground
        (2.66, 0.05, -2.00),  # set the bucket edge on the ground
        (1.81, 0.05, -2.05),  # draw in along the ground
        (0.96, 0.05, -2.20),  # ... to the end of the 1.7 m levelling length
        (1.20, 0.35, -2.40),  # lift off
        (2.55, 0.30, -1.80),  # reach out to the start pose
    ))  # fmt: skip


WAYPOINTS: dict[str, Callable[[LinkageParams, float], tuple[Waypoint, ...]]] = {
    "jcmas_digging": _digging,
    "jcmas_levelling": _levelling,
}


def get_cycle(name: str, params: MachineParams, control_dt: float) -> Cycle:
    """The cycle ``name`` for a machine at a control rate; a clear error names known cycles."""
    if name not in WAYPOINTS:
        raise ValueError(f"cycle: unknown cycle {name!r}; known: {sorted(WAYPOINTS)}")
    waypoints = WAYPOINTS[name](params.linkage, float(params.duty.length_scale))
    return build_cycle(name, params, waypoints, control_dt)
