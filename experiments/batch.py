"""One batch of per-machine pytrees (machine parameters, env parameters, controllers): what lets
the benchmark run both machines through one compiled program.

The machines' parameter sets share one structure but not every shape: ``jcb_micro`` has two
relief valves on its gallery, ``casoli_9t`` one. :func:`stack` pads each set of relief valves to
the batch's largest with closed ones (zero conductance), whose flow, slope and loss are zero, so
every machine's run is the run it would have alone, to float32 rounding (XLA evaluates a longer
array of valves along other vector paths: tests/test_batch.py).
"""

from collections.abc import Sequence
from typing import Any

import equinox as eqx
import jax
from jax import numpy as jnp

from excavator_env.params.types import ReliefParams


def _is_relief(node: Any) -> bool:
    return isinstance(node, ReliefParams)


def closed_reliefs(relief: ReliefParams, n: int) -> ReliefParams:
    """``relief`` padded to ``n`` valves with closed ones: conductance 0 [m^3/(s Pa)] at the
    last valve's cracking pressure [Pa]."""
    pad = n - relief.p_crack.shape[0]
    return eqx.tree_at(
        lambda r: (r.p_crack, r.conductance),
        relief,
        (jnp.pad(relief.p_crack, (0, pad), mode="edge"), jnp.pad(relief.conductance, (0, pad))),
    )


def _stack_leaves(*leaves: Any) -> jax.Array:
    return jnp.stack([jnp.asarray(x) for x in leaves])


def stack(trees: Sequence[Any]) -> Any:
    """``trees`` (one structure) stacked along a new leading axis, each :class:`ReliefParams`
    padded by :func:`closed_reliefs` to the most valves any tree has at its place."""

    def stacked(*nodes: Any) -> Any:
        if not _is_relief(nodes[0]):
            return _stack_leaves(*nodes)
        n = max(node.p_crack.shape[0] for node in nodes)
        return jax.tree.map(_stack_leaves, *(closed_reliefs(node, n) for node in nodes))

    return jax.tree.map(stacked, *trees, is_leaf=_is_relief)
