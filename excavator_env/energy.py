"""The energy ledger (DESIGN.md section 4): cumulative joules per category and the balance residual.

Loss categories are sums of the loss powers that the components return; ``actuator_work`` is the
mechanical side (change of potential and kinetic energy plus work against external forces) and
``fluid_stored`` the change of compression energy, both from state functions. ``residual`` is
what is left of ``input``: the measured imbalance, never forced to zero.
"""

from typing import NamedTuple

from jax import Array
from jax import numpy as jnp

LOSS_KEYS = ("pump", "pav", "prv", "valves", "compensators", "hoses", "actuators")
LEDGER_KEYS = ("input", *LOSS_KEYS, "actuator_work", "fluid_stored", "residual")
SHARE_KEYS = (*LOSS_KEYS, "actuator_work")
AGREEMENT_REL = 0.01  # DESIGN.md section 3: 1 % of max(|E_k|, floor) ...
AGREEMENT_FLOOR = 0.01  # ... with the floor at 1 % of input (keeps near-zero categories honest)


def with_residual(step: dict[str, Array]) -> dict[str, Array]:
    """Complete a step's energies [J] with every ledger key, ``residual`` last."""
    full = {key: step.get(key, jnp.zeros_like(step["input"])) for key in LEDGER_KEYS[:-1]}
    spent = sum(full[key] for key in (*LOSS_KEYS, "actuator_work", "fluid_stored"))
    full["residual"] = full["input"] - spent
    return full


class Ledger(NamedTuple):
    """Cumulative energies [J] per ledger key, with Kahan compensation terms (float32 safe)."""

    total: dict[str, Array]
    compensation: dict[str, Array]


def ledger_init(dtype: jnp.dtype | None = None) -> Ledger:
    """An empty ledger, in the default float type (float64 under ``jax.enable_x64``)."""
    zeros = {key: jnp.zeros((), dtype or jnp.result_type(float)) for key in LEDGER_KEYS}
    return Ledger(zeros, dict(zeros))


def ledger_add(ledger: Ledger, step: dict[str, Array]) -> Ledger:
    """Add one step's energies with compensated (Kahan) summation."""

    def kahan(total: Array, comp: Array, value: Array) -> tuple[Array, Array]:
        y = value - comp
        t = total + y
        return t, (t - total) - y

    pairs = {k: kahan(ledger.total[k], ledger.compensation[k], step[k]) for k in LEDGER_KEYS}
    return Ledger({k: v[0] for k, v in pairs.items()}, {k: v[1] for k, v in pairs.items()})


def shares(energy: dict[str, float]) -> dict[str, float]:
    """Fractions of ``input`` (0.32, not 32) per loss category and actuator work."""
    total = energy["input"]
    return {key: float(energy[key]) / total if total else 0.0 for key in SHARE_KEYS}


def agreement_shares(result: dict[str, float], reference: dict[str, float]) -> dict[str, float]:
    """Each category's |difference| from ``reference`` [J] over DESIGN.md section 3's bound for
    convergence and reference solves (a share of 1 or more fails it); ``residual`` left out."""
    shares = {}
    for key in LEDGER_KEYS[:-1]:
        bound = AGREEMENT_REL * max(abs(reference[key]), AGREEMENT_FLOOR * reference["input"])
        shares[key] = abs(result[key] - reference[key]) / bound
    return shares
