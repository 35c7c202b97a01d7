"""``render_mode="rgb_array"``: the linkage, its reference path and the chamber pressures.

The figure is built once per env and params (:class:`FrameRenderer`); a frame moves the front's
line and the pressure bars and redraws the canvas, a few milliseconds where building a figure
per frame took half a second (issue 16; ``render_ms`` of ``benchmarks/sb3_paths.py``).
"""

from __future__ import annotations

import jax
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from excavator_env.envs.core import EnvParams, EnvState, Excavator
from excavator_env.plant import linkage

FIGURE_SIZE = (6.4, 4.0)  # [in] at 100 dpi: a 640 x 400 image
DPI = 100
PRESSURE_LABELS = ("boom A", "arm A", "bkt A", "boom B", "arm B", "bkt B")


@jax.jit
def _tip_path(params: EnvParams) -> jax.Array:
    """[m] the bucket tip along the cycle's reference strokes, (n_steps, 2)."""
    lk = params.machine.linkage
    return jax.vmap(
        lambda x: linkage.tip_position(lk, linkage.angles_from_strokes(lk, x, params.theta_guess))
    )(params.x_ref)


@jax.jit
def _frame_data(params: EnvParams, state: EnvState) -> tuple[jax.Array, jax.Array]:
    """[m] joint positions (4, 2) and [MPa] gauge chamber pressures, cap sides then rod sides."""
    joints = linkage.joint_positions(params.machine.linkage, state.plant.theta)
    gauge = jax.numpy.concatenate([state.plant.p_a, state.plant.p_b])
    return joints, (gauge - params.machine.fluid.p_tank) / 1e6


class FrameRenderer:
    """One figure for one env's params: :meth:`frame` draws a state into it."""

    def __init__(self, core: Excavator, params: EnvParams) -> None:
        self.params = params
        lk = params.machine.linkage
        tips = np.asarray(_tip_path(params))[: int(params.cycle_steps)]
        self.figure = Figure(figsize=FIGURE_SIZE, dpi=DPI)
        FigureCanvasAgg(self.figure)  # its own canvas: pyplot's backend is left alone
        ax, bars = self.figure.subplots(1, 2, gridspec_kw={"width_ratios": [3, 1]})
        ax.plot(*tips.T, "--", color="0.6", lw=1, label="reference tip path")
        (self._front,) = ax.plot([], [], "-o", color="tab:orange", lw=3, ms=4, label="front")
        ax.axhline(float(lk.ground_y), color="0.3", lw=1)
        reach = float(np.sum(np.abs(np.asarray(lk.boom_length)))
                      + np.sum(np.abs(np.asarray(lk.arm_length))))  # fmt: skip
        reach += float(np.linalg.norm(np.asarray(lk.bucket_tip)))
        ax.set_xlim(-0.3 * reach, 1.1 * reach)
        ax.set_ylim(min(float(lk.ground_y), float(tips[:, 1].min())) - 0.2 * reach, 1.0 * reach)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"{core.machine_name} / {core.circuit_name} / {core.cycle_name}", fontsize=9)
        # the cycle's progress as a bar along the bottom: text redrawn per frame took 5 ms
        (self._progress,) = ax.plot([0.0, 0.0], [0.0, 0.0], color="tab:red", lw=4,
                                    transform=ax.transAxes, clip_on=False)  # fmt: skip
        self._steps = int(params.cycle_steps)
        ax.legend(fontsize=7, loc="upper right")
        self._bars = bars.barh(PRESSURE_LABELS, np.zeros(6),
                               color=["tab:blue"] * 3 + ["tab:green"] * 3)  # fmt: skip
        bars.set_xlim(0.0, 1.1 * float(params.pressure_scale) / 1e6)  # the highest relief
        bars.set_xlabel("MPa", fontsize=8)
        bars.tick_params(labelsize=7)
        self.figure.tight_layout()
        # blitting: the axes, ticks and path drawn once; a frame pastes them and draws the
        # moving artists over them (a full redraw took about 60 ms)
        self._moving = (self._front, self._progress, *self._bars)
        for artist in self._moving:
            artist.set_animated(True)
        self.figure.canvas.draw()
        self._background = self.figure.canvas.copy_from_bbox(self.figure.bbox)

    def frame(self, state: EnvState) -> np.ndarray:
        """An (H, W, 3) uint8 image of ``state``: the front, the tip's reference path, the
        chamber pressures."""
        joints, pressures = jax.device_get(_frame_data(self.params, state))
        self._front.set_data(joints[:, 0], joints[:, 1])
        for bar, value in zip(self._bars, pressures, strict=True):
            bar.set_width(float(value))
        self._progress.set_xdata([0.0, min(int(state.step) / self._steps, 1.0)])
        canvas = self.figure.canvas
        canvas.restore_region(self._background)
        for artist in self._moving:
            self.figure.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()
