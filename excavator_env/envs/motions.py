"""Random reference motions: a training distribution wider than one cycle (task layer).

A policy trained on one cycle only ever sees that cycle's pressures, spool commands and
reference previews; another cycle's lie outside them. A random motion is a chain of random
bucket poses joined by the cycles' own builder (:func:`excavator_env.cycles.jcmas.build_cycle`)
under the machine's timing rule, so it is as feasible for the machine as a JCMAS cycle:

- it starts at the training cycle's first pose;
- at each further pose each cylinder moves, with probability ``move_probability``, to a stroke
  drawn uniformly within :data:`STROKE_MARGIN` of its ends, and holds otherwise (at least one
  moves): single, paired and whole-front motions all occur;
- each motion's pace is drawn uniformly in [1, ``pace_max``]: the timing rule's supply and
  section flows are divided by it, so a motion is as fast as a JCMAS cycle or slower, never
  faster;
- it runs for the training cycle's length; nothing of any named cycle but its first pose and
  the machine's timing rule enters it.

In training (``env.motions`` of ``excavator-gym train``'s config) a share of the batch's envs
each follows one motion of a bank for the whole run while the others follow the cycle: params
whose references carry a leading ``num_envs`` axis (:func:`per_env_references`), the rest of
the params shared (:func:`reference_axes`).
"""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.cycles.jcmas import Waypoint, build_cycle, inverse_kinematics, segment_durations
from excavator_env.envs.core import EnvParams, held
from excavator_env.params.types import LinkageParams, MachineParams
from excavator_env.plant import linkage

STROKE_MARGIN = 0.1  # [-] of stroke, estimate: poses stay off the end stops by more than the
# tracking budget's 8 % max error, so the operator never meets a stop while tracking
POSE_RTOL = 1e-6  # [-] of stroke: a pose rebuilt through the builder's inverse kinematics
# must come back to the drawn strokes (another arm branch would not)


def random_motions(
    machine: MachineParams,
    control_dt: float,
    start: np.ndarray,
    theta_guess: np.ndarray,
    n_steps: int,
    count: int,
    pace_max: float,
    move_probability: float,
    seed: int,
) -> tuple[np.ndarray, np.ndarray]:
    """``count`` random motions of ``n_steps`` control steps from the strokes ``start`` [m]
    (3,): references ``x_ref`` [m] and ``v_ref`` [m/s], each (count, n_steps, 3). The front's
    joint angles stay on the branch of ``theta_guess`` [rad] (3,). Same seed, same motions."""
    if not 1.0 <= pace_max <= 4.0:
        raise ValueError(f"motions.pace_max: {pace_max} must be in [1, 4]")
    if not 0.0 < move_probability <= 1.0:
        raise ValueError(f"motions.move_probability: {move_probability} must be in (0, 1]")
    lk, rule = machine.linkage, machine.duty
    stroke = np.asarray(lk.cylinder_stroke)
    pose_of = jax.jit(lambda x: _pose(lk, x, jnp.asarray(theta_guess)))
    strokes_of = jax.jit(lambda theta: linkage.strokes(lk, theta))
    rng = np.random.default_rng(seed)
    x_refs, v_refs = [], []
    for index in range(count):
        pace = rng.uniform(1.0, pace_max)
        paced = eqx.tree_at(lambda m: (m.duty.supply_flow, m.duty.section_flow), machine,
                            (rule.supply_flow / pace, rule.section_flow / pace))  # fmt: skip
        knots = [np.asarray(start, float)]
        duration = float(rule.settle)
        # poses until the motion outlasts n_steps: build_cycle's length, its segments
        # overlapping by one ramp, plus the settle
        while len(knots) < 2 or duration < n_steps * control_dt:
            moves = rng.random(3) < move_probability
            moves[rng.integers(3)] = True
            drawn = rng.uniform(STROKE_MARGIN, 1.0 - STROKE_MARGIN, 3) * stroke
            knots.append(np.where(moves, drawn, knots[-1]))
            segment = float(segment_durations(paced, np.stack(knots[-2:]))[0])
            duration += segment - (float(rule.ramp) if len(knots) > 2 else 0.0)
        waypoints = tuple(Waypoint(*map(float, pose_of(jnp.asarray(k)))) for k in knots)
        for knot, waypoint in zip(knots, waypoints, strict=True):
            rebuilt = np.asarray(strokes_of(inverse_kinematics(lk, waypoint)))
            if np.max(np.abs(rebuilt - knot) / stroke) > POSE_RTOL:
                raise ValueError(f"motions: pose {knot} lies on another arm branch than "
                                 "the cycles' (theta_guess)")  # fmt: skip
        cycle = build_cycle(f"motion_{index}", paced, waypoints, control_dt)
        x_refs.append(cycle.x_ref[:n_steps])
        v_refs.append(cycle.v_ref[:n_steps])
    return np.stack(x_refs), np.stack(v_refs)


def _pose(lk: LinkageParams, strokes: jax.Array, theta_guess: jax.Array) -> jax.Array:
    """The bucket pose (tip x, tip y [m], bucket angle [rad]) at cylinder strokes [m] (3,)."""
    theta = linkage.angles_from_strokes(lk, strokes, theta_guess)
    return jnp.concatenate([linkage.tip_position(lk, theta), jnp.sum(theta, keepdims=True)])


def per_env_references(
    params: EnvParams, x_ref: np.ndarray, v_ref: np.ndarray, share: float, num_envs: int
) -> EnvParams:
    """``params`` whose references carry a leading ``num_envs`` axis: the last ``share`` of
    the envs (rounded) each follow one motion of ``x_ref``, ``v_ref`` (count, n_steps, 3) in
    turn, the others ``params``' cycle; rows padded to the longer by holding the last pose."""
    if not 0.0 <= share < 1.0:
        raise ValueError(f"motions.share: {share} must be in [0, 1): some envs keep the cycle")
    moving = round(share * num_envs)
    rows = max(params.x_ref.shape[0], x_ref.shape[1])
    picks = np.arange(moving) % x_ref.shape[0]
    fixed = num_envs - moving
    xs = np.concatenate([np.broadcast_to(held(np.asarray(params.x_ref), rows), (fixed, rows, 3)),
                         held(x_ref[picks], rows)])  # fmt: skip
    vs = np.concatenate([np.broadcast_to(held(np.asarray(params.v_ref), rows), (fixed, rows, 3)),
                         held(v_ref[picks], rows)])  # fmt: skip
    lengths = np.concatenate([np.full(fixed, int(params.cycle_steps)),
                              np.full(moving, x_ref.shape[1])])  # fmt: skip
    return eqx.tree_at(lambda p: (p.x_ref, p.v_ref, p.cycle_steps), params,
                       (jnp.asarray(xs, params.x_ref.dtype), jnp.asarray(vs, params.v_ref.dtype),
                        jnp.asarray(lengths, jnp.int32)))  # fmt: skip


def reference_axes(params: EnvParams) -> Any:
    """The ``vmap`` axes of :func:`per_env_references`' params: 0 for the references and the
    cycle's length, None (shared) for everything else."""
    axes = jax.tree.map(lambda _: None, params)
    return eqx.tree_at(lambda p: (p.x_ref, p.v_ref, p.cycle_steps), axes, (0, 0, 0),
                       is_leaf=lambda x: x is None)  # fmt: skip
