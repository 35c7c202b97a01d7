"""Oracles: the best command sequence of one channel over a whole cycle, found knowing the cycle.

An oracle frames what the hardware allows (issue 14 item 4): on one machine and one cycle, the
schedule of a channel that spends the least input while the operator tracks within the
tracking budget. ``experiments/oracles.py`` finds it by CMA-ES (``cma``) from three starts (the
baseline's commands, the tuned constant's, a random schedule; with the valves also the pump
oracle's schedule) and writes
``baselines/oracles.json``; the benchmark replays the best schedule through the env's own loop.

A schedule is piecewise linear in time: ``knots`` values in [0, 1] evenly spaced from the
cycle's first control step to its last, per channel.

- ``oracle_pump`` (``electro_hydraulic``, ``pump`` mode): the displacement fraction.
- ``oracle_pump_valves`` (``electro_hydraulic``, ``pump_valves``): the displacement fraction,
  and per section a multiplier on the operator's spool command, ``spool = op R^(2 u - 1)``
  for a knot value ``u`` (clipped to the spool's travel; ``u = 1/2`` is the operator's own
  command, ``R`` is :data:`SPOOL_GAIN_RANGE`). Opening wider than the operator asks opens the
  meter-out edge too, and the pump's flow meters the motion: the mechanism by which the valve
  channel saves; closing one section below the operator's command shifts a short pump's flow
  to the others, which the learned policies do too.
- ``oracle_drive_speed`` (``open_centre``, ``pump``): the drive speed's fraction of its range.

The search is open loop in the pump entry (the operator still closes the loop on the spools),
which full knowledge of a deterministic cycle allows.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import jax
import numpy as np
from jax import Array
from jax import numpy as jnp

from excavator_env.envs.core import OBS_OPERATOR_SPOOL, EnvParams, Excavator
from excavator_env.envs.episode import Act, run_episode
from excavator_env.fingerprint import code_fingerprint

ORACLE_FILE = Path(__file__).parent / "oracles.json"
ORACLE_SCHEMA = "excavator-gym/oracles/v2"  # v2: spool multipliers R^(2u-1), not 1 + u
PUMP_KNOTS = 24  # [-] 0.68 s apart on a 15.8 s cycle: the cycle's phases last 1-3 s
GAIN_KNOTS = 12  # [-] per section, 1.4 s apart: the spool gains follow the phases only
# [-] the multiplier spans [1/R, R]: the learned pump-valve policy on casoli_9t digging runs
# its spools at 0.1-5 times the operator's command (10th-90th percentile, session 29)
SPOOL_GAIN_RANGE = 4.0
OPERATOR_GAIN_KNOT = 0.5  # [-] the knot value of the multiplier 1: the operator's own command
ORACLE_METHOD = ("CMA-ES (cma) over the knots from the baseline's schedule, the tuned "
                 "constant's and a random one, with the valves also the pump oracle's")  # fmt: skip
SCHEDULE_KNOTS = {"pump": (PUMP_KNOTS,), "pump_valves": (PUMP_KNOTS, *(3 * (GAIN_KNOTS,)))}


def interpolation(n_steps: int, n_knots: int) -> np.ndarray:
    """(n_steps, n_knots) weights of a piecewise-linear schedule at each control step."""
    position = np.linspace(0.0, n_knots - 1.0, n_steps)
    lower = np.minimum(np.floor(position).astype(int), n_knots - 2)
    frac = position - lower
    weights = np.zeros((n_steps, n_knots))
    weights[np.arange(n_steps), lower] = 1.0 - frac
    weights[np.arange(n_steps), lower + 1] = frac
    return weights


def schedule_table(action_mode: str, n_steps: int, knots: Array) -> Array:
    """(n_steps, channels) per-step values in [0, 1] of the flat knot vector ``knots``
    (its length: the sum of :data:`SCHEDULE_KNOTS` of the mode)."""
    columns, start = [], 0
    for n_knots in SCHEDULE_KNOTS[action_mode]:
        w = jnp.asarray(interpolation(n_steps, n_knots), jnp.float32)
        columns.append(w @ jnp.clip(knots[start : start + n_knots], 0.0, 1.0))
        start += n_knots
    return jnp.stack(columns, axis=-1)


def controller(core: Excavator, table: Array) -> tuple[Act, Any]:
    """The schedule ``table`` (n_steps, channels) as a controller of the env, ``(act,
    carry0)``: its carry is the step index."""

    def act(step: Array, obs: Array) -> tuple[Array, Array]:
        row = table[jnp.minimum(step, table.shape[0] - 1)]
        pump = 2.0 * row[:1] - 1.0
        if core.action_mode == "pump":
            return pump, step + 1
        gain = SPOOL_GAIN_RANGE ** (2.0 * row[1:] - 1.0)
        spool = jnp.clip(obs[OBS_OPERATOR_SPOOL] * gain, -1.0, 1.0)
        return jnp.concatenate([pump, spool]), step + 1

    return act, jnp.asarray(0, jnp.int32)


def schedule_episode(core: Excavator, params: EnvParams, table: Array) -> dict[str, Any]:
    """The env's own episode (:func:`run_episode`, from the cycle's start, randomisation off)
    under the schedule ``table`` (n_steps, channels): what the search scores and the benchmark
    replays."""
    act, carry0 = controller(core, table)
    return run_episode(core, params, jax.random.PRNGKey(0), act, carry0)


@cache
def _shipped() -> dict:
    if not ORACLE_FILE.is_file():
        raise ValueError(f"{ORACLE_FILE}: missing; run python experiments/oracles.py")
    data = json.loads(ORACLE_FILE.read_text())
    if data.get("schema") != ORACLE_SCHEMA:
        raise ValueError(f"{ORACLE_FILE}: schema {data.get('schema')!r}, not {ORACLE_SCHEMA!r}")
    return data


def load_oracle(strategy: str, machine: str, cycle: str) -> dict:
    """The shipped oracle entry of ``strategy`` on ``machine`` and ``cycle`` (its ``knots``,
    result and the spread of its starts); an error naming what is missing."""
    from baselines import STRATEGIES

    data = _shipped()
    try:
        entry = data["oracles"][strategy][machine][cycle]
    except KeyError as missing:
        raise ValueError(f"{ORACLE_FILE}: no oracle {strategy}/{machine}/{cycle} ({missing}); "
                         "run python experiments/oracles.py") from None  # fmt: skip
    wanted = sum(SCHEDULE_KNOTS[STRATEGIES[strategy].action_mode])
    if len(entry["knots"]) != wanted:
        raise ValueError(f"{ORACLE_FILE}: {strategy}/{machine}/{cycle}: knots: "
                         f"{len(entry['knots'])} values, the schedule takes {wanted}")  # fmt: skip
    return entry


def check_conditions(control_dt: float, sim_dt: float, operator_gains: dict) -> None:
    """Refuse, by name, a replay on another plant, or under other step sizes or operator gains
    than the shipped oracles were found under: their schedules are optimal for those only."""
    data = _shipped()
    if data["code_fingerprint"] != code_fingerprint():
        raise ValueError(f"{ORACLE_FILE}: code_fingerprint: found on plant code "
                         f"{data['code_fingerprint']!r}, the plant is {code_fingerprint()!r}; "
                         "run python experiments/retrain_shipped.py")  # fmt: skip
    for key, value in (("control_dt", control_dt), ("sim_dt", sim_dt)):
        if value != data[key]:
            raise ValueError(f"integrator.{key}: the oracles in {ORACLE_FILE} were found at "
                             f"{key} {data[key]} s, not {value} s")  # fmt: skip
    for key, value in operator_gains.items():
        if value is not None:
            raise ValueError(f"operator.{key}: the oracles in {ORACLE_FILE} were found with the "
                             f"machines' default operator gains, not {key} {value}")  # fmt: skip


def shipped_fingerprint() -> str:
    """The plant code fingerprint the shipped oracles were found on."""
    return _shipped()["code_fingerprint"]
