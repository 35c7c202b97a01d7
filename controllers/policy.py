"""A learned policy as a controller: an MLP's deterministic forward pass, pure JAX, no trainer.

``init``/``update`` like every controller; ``update(params, state, obs) -> (action, state)``
normalises the observation with the training's statistics, runs the layers and maps the output
into the action box (``clip`` for a Gaussian policy's mean, as the env clips; ``tanh`` for a
squashed one such as SAC's).

The checkpoint format, one for every trainer (:func:`save`, :func:`load`): a directory with
``policy.safetensors`` (``layers.<i>.weight`` (in, out), ``layers.<i>.bias``, ``obs_mean``,
``obs_var``, float32) and ``policy.json``, its metadata: what it drives (observation size,
action mode, machine, circuit, cycle, ``control_dt``, ``sim_dt``), how (activation, output,
normaliser clip and epsilon), the SHA-256 of the plant's parameters and the code version.
:func:`check_matches` refuses an env the checkpoint was not trained for, naming the mismatch.
"""

from __future__ import annotations

import hashlib
import json
import os
from typing import Any

import equinox as eqx
import jax
import numpy as np
from jax import Array
from jax import numpy as jnp

FORMAT = "excavator-gym/policy/v1"
WEIGHTS_FILE = "policy.safetensors"
METADATA_FILE = "policy.json"
ACTIVATIONS = {"tanh": jnp.tanh, "relu": jax.nn.relu}
OUTPUTS = ("clip", "tanh")
# what a checkpoint must share with the env it drives (the cycle may differ: it is the task)
MATCHED = ("observation_size", "action_size", "action_mode", "machine", "circuit",
           "control_dt", "sim_dt", "plant_sha256", "code_version")  # fmt: skip


class PolicyParams(eqx.Module):
    """An MLP policy with its observation normaliser, as data."""

    weights: tuple[Array, ...]  # [-] per layer, (inputs, outputs)
    biases: tuple[Array, ...]  # [-] per layer, (outputs,)
    obs_mean: Array  # [-] running mean of the observations, (obs_size,)
    obs_var: Array  # [-] running variance, (obs_size,)
    activation: str = eqx.field(static=True)  # between layers: a key of ACTIVATIONS
    output: str = eqx.field(static=True)  # "clip" or "tanh" onto [-1, 1]
    obs_clip: float = eqx.field(static=True)  # [-] normalised observations clipped to +-this
    obs_epsilon: float = eqx.field(static=True)  # [-] added to the variance


def init(params: PolicyParams) -> None:
    """The policy has no memory."""
    del params


def normalise(params: PolicyParams, obs: Array) -> Array:
    """Observations (..., obs_size) standardised with the training's statistics, clipped."""
    scaled = (obs - params.obs_mean) / jnp.sqrt(params.obs_var + params.obs_epsilon)
    return jnp.clip(scaled, -params.obs_clip, params.obs_clip)


def update(params: PolicyParams, state: None, obs: Array) -> tuple[Array, None]:
    """The deterministic action in [-1, 1] (action_size,) for the observation (obs_size,)."""
    h = normalise(params, obs)
    last = len(params.weights) - 1
    for i, (w, b) in enumerate(zip(params.weights, params.biases, strict=True)):
        h = h @ w + b
        if i < last:
            h = ACTIVATIONS[params.activation](h)
    action = jnp.tanh(h) if params.output == "tanh" else jnp.clip(h, -1.0, 1.0)
    return action, state


def plant_sha256(machine: Any) -> str:
    """SHA-256 of a parameter pytree's leaves (float64 bytes, in tree order)."""
    digest = hashlib.sha256()
    for leaf in jax.tree.leaves(machine):
        digest.update(np.ascontiguousarray(np.asarray(leaf, dtype=np.float64)).tobytes())
    return digest.hexdigest()


def env_metadata(core: Any, machine: Any) -> dict[str, Any]:
    """What a checkpoint records of the env it was trained on (``core``: an
    :class:`excavator_env.envs.core.Excavator`; ``machine``: its machine params)."""
    import excavator_env
    from excavator_env.envs.core import OBS_SIZE

    return {
        "observation_size": OBS_SIZE,
        "action_size": core.action_size,
        "action_mode": core.action_mode,
        "machine": core.machine_name,
        "circuit": core.circuit_name,
        "cycle": core.cycle_name,
        "control_dt": core.control_dt,
        "sim_dt": core.sim_dt,
        "plant_sha256": plant_sha256(machine),
        "code_version": excavator_env.__version__,
    }


def check_matches(metadata: dict[str, Any], core: Any, machine: Any) -> None:
    """A ValueError naming every field in which the checkpoint and the env differ."""
    wanted = env_metadata(core, machine)
    diffs = []
    for key in MATCHED:
        mine, theirs = metadata.get(key), wanted[key]
        same = np.isclose(mine, theirs, rtol=1e-9) if isinstance(theirs, float) else mine == theirs
        if not same:
            diffs.append(f"{key}: checkpoint {mine!r}, env {theirs!r}")
    if diffs:
        raise ValueError("checkpoint does not match the env: " + "; ".join(diffs))


def save(directory: str, params: PolicyParams, metadata: dict[str, Any]) -> None:
    """Write ``policy.safetensors`` and ``policy.json`` into ``directory``."""
    from safetensors.numpy import save_file

    os.makedirs(directory, exist_ok=True)
    tensors = {"obs_mean": params.obs_mean, "obs_var": params.obs_var}
    for i, (w, b) in enumerate(zip(params.weights, params.biases, strict=True)):
        tensors[f"layers.{i}.weight"], tensors[f"layers.{i}.bias"] = w, b
    save_file({k: np.asarray(v, np.float32) for k, v in tensors.items()},
              os.path.join(directory, WEIGHTS_FILE))  # fmt: skip
    meta = {
        "format": FORMAT, **metadata, "layers": len(params.weights),
        "activation": params.activation, "output": params.output,
        "obs_clip": params.obs_clip, "obs_epsilon": params.obs_epsilon,
    }  # fmt: skip
    with open(os.path.join(directory, METADATA_FILE), "w") as fh:
        json.dump(meta, fh, indent=2, sort_keys=True)


def load(directory: str) -> tuple[PolicyParams, dict[str, Any]]:
    """The policy and its metadata from a checkpoint directory; a missing file, another format or
    inconsistent arrays are errors that say so."""
    from safetensors.numpy import load_file

    meta_path = os.path.join(directory, METADATA_FILE)
    weights_path = os.path.join(directory, WEIGHTS_FILE)
    for path in (meta_path, weights_path):
        if not os.path.isfile(path):
            raise ValueError(f"checkpoint {directory}: no {os.path.basename(path)}")
    with open(meta_path) as fh:
        meta = json.load(fh)
    if meta.get("format") != FORMAT:
        raise ValueError(f"checkpoint {directory}: format {meta.get('format')!r}, not {FORMAT!r}")
    if meta["activation"] not in ACTIVATIONS or meta["output"] not in OUTPUTS:
        raise ValueError(f"checkpoint {directory}: activation {meta['activation']!r} or output "
                         f"{meta['output']!r} unknown")  # fmt: skip
    arrays = load_file(weights_path)
    n = int(meta["layers"])
    weights = tuple(jnp.asarray(arrays[f"layers.{i}.weight"]) for i in range(n))
    biases = tuple(jnp.asarray(arrays[f"layers.{i}.bias"]) for i in range(n))
    sizes = [meta["observation_size"]] + [w.shape[1] for w in weights]
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        if w.shape != (sizes[i], sizes[i + 1]) or b.shape != (sizes[i + 1],):
            raise ValueError(f"checkpoint {directory}: layer {i} has shapes {w.shape}, {b.shape}")
    if sizes[-1] != meta["action_size"]:
        raise ValueError(f"checkpoint {directory}: {sizes[-1]} outputs for "
                         f"{meta['action_size']} actions")  # fmt: skip
    params = PolicyParams(
        weights=weights, biases=biases, obs_mean=jnp.asarray(arrays["obs_mean"]),
        obs_var=jnp.asarray(arrays["obs_var"]), activation=meta["activation"],
        output=meta["output"], obs_clip=float(meta["obs_clip"]),
        obs_epsilon=float(meta["obs_epsilon"]),
    )  # fmt: skip
    return params, meta
