"""Random reference motions (excavator_env.envs.motions): deterministic, within the strokes and
the machine's timing rule, and each env of a batch on mixed references steps and resets as in a
batch all on its own references."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from excavator_env.envs.core import Excavator, with_references
from excavator_env.envs.motions import (
    STROKE_MARGIN,
    per_env_references,
    random_motions,
    reference_axes,
)
from excavator_env.envs.vector import autoreset_functions
from excavator_env.params import MACHINES
from experiments.train_config import TrainConfig

COUNT = 6  # motions drawn per machine
SHORT = 5  # [control steps] motions and cycle cut to this in the batch test: every env resets
STEPS = 12  # [control steps] stepped in the batch test (two resets of each env)
# [-] observations of an env in a mixed batch against the same env in a uniform one
# (tests/envs/test_envs.py's TRAJECTORY_ATOL: float32 rounding over a dozen steps; another
# env's references move the reference entries by O(0.1))
TRAJECTORY_ATOL = 1e-4
START_ATOL = 1e-4  # [m] a motion's first reference is one control step into a segment from rest
# at the cycle's first reference: it has moved less than this
ROUND_ATOL = 1e-9  # [m] float64 rounding of a stroke drawn at the margin and sampled back
SPREAD_SHARE = 0.3  # [-] of stroke each cylinder ranges over at least in the bank (six motions
# of uniform draws over 80 % of the stroke; a generator stuck near one pose gives far less)
TIMING_RTOL = 1e-6  # [-] the timing rule's peak flows, as the cycles meet them (test_cycles.py)


def _motions(machine: str, seed: int = 0, n_steps: int | None = None):
    core = Excavator.make(machine, "electro_hydraulic", "jcmas_digging", "pump")
    p = core.default_params
    steps = int(p.cycle_steps) if n_steps is None else n_steps
    refs = random_motions(p.machine, core.control_dt, np.asarray(p.x_ref[0]),
                          np.asarray(p.theta_guess), steps, COUNT, 2.0, 0.6, seed)  # fmt: skip
    return core, p, refs


@pytest.mark.parametrize("machine", MACHINES)
def test_motions_start_at_the_cycle_and_stay_within_strokes_and_timing_rule(machine):
    _, p, (x_ref, v_ref) = _motions(machine)
    assert x_ref.shape == v_ref.shape == (COUNT, int(p.cycle_steps), 3)
    stroke = np.asarray(p.machine.linkage.cylinder_stroke)
    # the first pose is the cycle's, reached from rest; every later pose off the end stops
    first = np.broadcast_to(p.x_ref[0], (COUNT, 3))
    np.testing.assert_allclose(x_ref[:, 0], first, atol=START_ATOL)
    assert np.all(x_ref >= 0.0) and np.all(x_ref <= stroke)
    assert np.all(x_ref.max(axis=1) <= (1.0 - STROKE_MARGIN) * stroke + ROUND_ATOL)
    cyl, rule = p.machine.cylinders, p.machine.duty
    demand = np.where(v_ref > 0, np.asarray(cyl.area_a) * v_ref, -np.asarray(cyl.area_b) * v_ref)
    assert demand.sum(axis=-1).max() <= rule.supply_flow * (1.0 + TIMING_RTOL)
    assert demand.max() <= rule.section_flow * (1.0 + TIMING_RTOL)
    # the motions differ from each other and move every cylinder somewhere in the bank
    assert np.all(np.ptp(x_ref, axis=(0, 1)) > SPREAD_SHARE * stroke)
    assert not np.allclose(x_ref[0], x_ref[1])


def test_same_seed_same_motions_another_seed_others():
    _, _, (a, _) = _motions("jcb_micro", seed=3, n_steps=200)
    _, _, (b, _) = _motions("jcb_micro", seed=3, n_steps=200)
    _, _, (c, _) = _motions("jcb_micro", seed=4, n_steps=200)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_each_env_of_a_mixed_batch_steps_and_resets_on_its_own_references():
    core, p, (x_ref, v_ref) = _motions("jcb_micro", n_steps=SHORT)
    cycle = with_references(p, p.x_ref[: SHORT + 2], p.v_ref[: SHORT + 2])
    batched = per_env_references(cycle, x_ref, v_ref, share=0.5, num_envs=4)
    assert np.asarray(batched.cycle_steps).tolist() == [SHORT + 2, SHORT + 2, SHORT, SHORT]
    chains = jax.random.split(jax.random.PRNGKey(0), 4)
    actions = jnp.zeros((4, core.action_size))

    envs = autoreset_functions(core, 4, True, reference_axes(batched))
    reset, step = jax.jit(envs.reset), jax.jit(envs.step)  # one program for every run below

    def run(params):
        obs, carry = reset(chains, params)
        seen = [obs]
        for _ in range(STEPS):
            obs, carry, *_ = step(carry, actions, params)
            seen.append(obs)
        return np.stack(seen)

    together = run(batched)
    refs = (batched.x_ref, batched.v_ref, batched.cycle_steps)
    for i in range(4):
        # every env on env i's references: column i must be env i of the mixed batch
        alone = eqx.tree_at(lambda p: (p.x_ref, p.v_ref, p.cycle_steps), batched,
                            tuple(jnp.broadcast_to(r[i], r.shape) for r in refs))  # fmt: skip
        np.testing.assert_allclose(together[:, i], run(alone)[:, i], atol=TRAJECTORY_ATOL,
                                   err_msg=f"env {i}")  # fmt: skip


def test_bad_motion_settings_are_named():
    with pytest.raises(ValueError, match=r"motions\.share"):
        TrainConfig.model_validate({"env": {"motions": {"share": 0.5}},
                                    "algorithm": {"name": "sb3_ppo"}})  # fmt: skip
    for key, value in (("share", 1.0), ("pace_max", 0.5), ("count", 0)):
        with pytest.raises(ValueError, match=key):
            TrainConfig.model_validate({"env": {"motions": {key: value}}})
    core, p, (x_ref, v_ref) = _motions("jcb_micro", n_steps=SHORT)
    with pytest.raises(ValueError, match=r"motions\.share"):
        per_env_references(p, x_ref, v_ref, share=1.0, num_envs=4)
    with pytest.raises(ValueError, match=r"motions\.pace_max"):
        random_motions(p.machine, core.control_dt, np.asarray(p.x_ref[0]),
                       np.asarray(p.theta_guess), SHORT, 1, 5.0, 0.6, 0)  # fmt: skip
