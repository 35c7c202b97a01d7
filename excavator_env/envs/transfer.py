"""What crosses between Python and the compiled steps of the Gymnasium shells, in few arrays.

A jitted call pays for every leaf it is given or returns: the env's params have 179 leaves and
its state 38, which cost a single env's step about 0.26 ms of dispatch, more than its plant
(benchmarks/throughput.py, ``gym_env``). :class:`FlatLayout` packs a pytree into one flat array
per dtype, exactly; :func:`pack` and :class:`HostLayout` pack a step's outputs into the one array
the host reads.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import numpy as np
from jax import Array
from jax import numpy as jnp


def _columns(sizes: list[int]) -> tuple[slice, ...]:
    ends = np.cumsum(sizes).tolist()
    return tuple(slice(a, b) for a, b in zip([0, *ends[:-1]], ends, strict=True))


class FlatLayout(NamedTuple):
    """How a pytree packs into one flat array per dtype (no casts: int32 stays int32).

    Hashable, so a compiled function can be cached per layout: two pytrees of the same structure,
    shapes and dtypes share one, and replacing one by the other never recompiles.
    """

    treedef: Any
    shapes: tuple[tuple[int, ...], ...]  # each leaf's
    dtypes: tuple[np.dtype, ...]  # each leaf's
    groups: tuple[np.dtype, ...]  # the buffers' dtypes, in buffer order
    spans: tuple[tuple[int, int], ...]  # each leaf's (start, stop) in its dtype's buffer

    @classmethod
    def of(cls, tree: Any) -> FlatLayout:
        """The layout of ``tree`` (arrays, numbers or shape structs)."""
        leaves, treedef = jax.tree.flatten(tree)
        shapes = tuple(tuple(np.shape(leaf)) for leaf in leaves)
        dtypes = tuple(np.dtype(jnp.result_type(leaf)) for leaf in leaves)
        groups = tuple(sorted(set(dtypes), key=str))
        spans = [(0, 0)] * len(leaves)
        for group in groups:
            members = [i for i, dtype in enumerate(dtypes) if dtype == group]
            columns = _columns([int(np.prod(shapes[i])) for i in members])
            for i, column in zip(members, columns, strict=True):
                spans[i] = (column.start, column.stop)
        return cls(treedef, shapes, dtypes, groups, tuple(spans))

    def structs(self) -> tuple[jax.ShapeDtypeStruct, ...]:
        """The buffers' shapes and dtypes, for ``jax.eval_shape``."""
        ends = {group: 0 for group in self.groups}
        for dtype, (_, stop) in zip(self.dtypes, self.spans, strict=True):
            ends[dtype] = max(ends[dtype], stop)
        return tuple(jax.ShapeDtypeStruct((ends[group],), group) for group in self.groups)

    def pack(self, tree: Any, xp: Any = jnp) -> tuple[Any, ...]:
        """One flat array per dtype of ``groups``, built with the array module ``xp``: ``jnp``
        (inside or outside ``jit``) or ``numpy`` (a pytree on the host: nothing to compile)."""
        leaves = self.treedef.flatten_up_to(tree)
        return tuple(
            xp.concatenate([xp.ravel(xp.asarray(leaf, group)) for leaf, dtype in
                            zip(leaves, self.dtypes, strict=True) if dtype == group])
            for group in self.groups
        )  # fmt: skip

    def unpack(self, buffers: tuple[Any, ...]) -> Any:
        """The pytree back from :meth:`pack`'s buffers (jnp or numpy arrays: slices, no copy)."""
        index = {group: i for i, group in enumerate(self.groups)}
        leaves = [
            buffers[index[dtype]][start:stop].reshape(shape)
            for shape, dtype, (start, stop) in zip(
                self.shapes, self.dtypes, self.spans, strict=True
            )
        ]
        return jax.tree.unflatten(self.treedef, leaves)


class HostLayout(NamedTuple):
    """How a vector env's compiled step packs the outputs the host reads into one array
    (:func:`pack`): one transfer brings them all, where 39 took 0.75 ms a step at 1,024 envs,
    a tenth of the step."""

    treedef: Any
    columns: tuple[slice, ...]  # each leaf's columns of the packed array
    shapes: tuple[tuple[int, ...], ...]  # each leaf's shape after the batch axis
    dtypes: tuple[np.dtype, ...]

    @classmethod
    def of(cls, outputs: Any) -> HostLayout:
        """The layout of batched ``outputs`` (arrays or shape structs, the batch axis first)."""
        leaves, treedef = jax.tree.flatten(outputs)
        shapes = tuple(leaf.shape[1:] for leaf in leaves)
        columns = _columns([int(np.prod(shape)) for shape in shapes])
        return cls(treedef, columns, shapes, tuple(np.dtype(leaf.dtype) for leaf in leaves))

    def unpack(self, packed: np.ndarray) -> Any:
        """The outputs from ``packed`` (num_envs, width): views of one writable copy (a copy per
        leaf took 0.18 ms a step), contiguous where a leaf has several columns."""
        host = np.array(packed)
        leaves = []
        for columns, shape, dtype in zip(self.columns, self.shapes, self.dtypes, strict=True):
            leaf = host[:, columns].reshape((host.shape[0], *shape))
            if dtype != host.dtype:
                leaf = leaf.astype(dtype)
            elif shape:
                leaf = np.ascontiguousarray(leaf)
            leaves.append(leaf)
        return jax.tree.unflatten(self.treedef, leaves)


def pack(outputs: Any, batch_ndim: int) -> Array:
    """Every leaf of ``outputs`` flattened after its ``batch_ndim`` batch axes and concatenated
    in the widest float type (booleans as 0 and 1, exactly)."""
    leaves = jax.tree.leaves(outputs)
    wide = jnp.result_type(*[leaf for leaf in leaves if leaf.dtype != jnp.bool_])
    flat = [jnp.reshape(leaf, (*leaf.shape[:batch_ndim], -1)).astype(wide) for leaf in leaves]
    return jnp.concatenate(flat, axis=-1)
