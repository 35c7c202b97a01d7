"""``render_mode="rgb_array"``: the linkage, its reference path and the chamber pressures."""

import jax
import matplotlib
import numpy as np

from excavator_env.envs.core import EnvParams, EnvState, Excavator
from excavator_env.plant import linkage

matplotlib.use("Agg")
import matplotlib.pyplot as plt

FIGURE_SIZE = (6.4, 4.0)  # [in] at 100 dpi: a 640 x 400 image


def render_rgb(core: Excavator, params: EnvParams, state: EnvState) -> np.ndarray:
    """An (H, W, 3) uint8 image of the front now, the tip's reference path and the pressures."""
    lk = params.machine.linkage
    tips = jax.vmap(
        lambda x: linkage.tip_position(lk, linkage.angles_from_strokes(lk, x, params.theta_guess))
    )(params.x_ref)
    theta = state.plant.theta
    joints = np.asarray(linkage.joint_positions(lk, theta))
    p_t = params.machine.fluid.p_tank
    pressures = np.concatenate([np.asarray(state.plant.p_a), np.asarray(state.plant.p_b)])
    fig, (ax, bars) = plt.subplots(
        1, 2, figsize=FIGURE_SIZE, dpi=100, gridspec_kw={"width_ratios": [3, 1]}
    )
    ax.plot(*np.asarray(tips).T, "--", color="0.6", lw=1, label="reference tip path")
    ax.plot(*joints.T, "-o", color="tab:orange", lw=3, ms=4, label="front")
    ax.axhline(float(lk.ground_y), color="0.3", lw=1)
    ax.set_aspect("equal")
    ax.set_title(f"{core.machine_name} / {core.circuit_name}, step {int(state.step)}", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    labels = ["boom A", "arm A", "bkt A", "boom B", "arm B", "bkt B"]
    bars.barh(labels, (pressures - p_t) / 1e6, color=["tab:blue"] * 3 + ["tab:green"] * 3)
    bars.set_xlabel("MPa", fontsize=8)
    bars.tick_params(labelsize=7)
    fig.tight_layout()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image
