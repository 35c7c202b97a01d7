"""Both machines in one batch (experiments/batch.py): the closed relief valves that pad
``casoli_9t``'s one gallery relief to ``jcb_micro``'s two change no flow or slope."""

import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.params import get_machine
from excavator_env.plant import valves
from experiments.batch import closed_reliefs, stack

# [-] two float32 ulps: XLA evaluates the smooth cracking corner of a (3,) and of a (1,) array
# along different vector paths, so the open valve's own flow differs in its last bit
RELIEF_ROUNDING = 2.4e-7


def test_closed_relief_valves_pass_nothing():
    relief = get_machine("casoli_9t").relief
    padded = closed_reliefs(relief, 3)
    assert padded.p_crack.shape == padded.conductance.shape == (3,)
    pressures = jnp.linspace(0.0, 1.5 * float(relief.p_crack[0]), 301)  # [Pa] through cracking
    for p in pressures:
        alone, beside = valves.relief_flow(relief, p), valves.relief_flow(padded, p)
        np.testing.assert_allclose(beside, alone, rtol=RELIEF_ROUNDING, atol=0.0)


def test_both_machines_stack_into_one_batch_each_as_it_is():
    machines = [get_machine("jcb_micro"), get_machine("casoli_9t")]
    batch = stack(machines)
    assert batch.relief.p_crack.shape == (2, 2)
    for k, machine in enumerate(machines):
        n = machine.relief.p_crack.shape[0]
        row = jax.tree.map(lambda leaf, k=k: leaf[k], batch)
        np.testing.assert_array_equal(row.relief.p_crack[:n], machine.relief.p_crack)
        np.testing.assert_array_equal(row.relief.conductance[n:], 0.0)
        np.testing.assert_array_equal(row.cylinders.area_b, machine.cylinders.area_b)
