"""Vaporous cavitation in the cylinder chambers: the discrete vapour cavity model (DVCM).

Where the oil would be pulled below its vapour pressure, a vapour cavity opens instead: the
chamber stays at ``p_v`` and the volume its flows and piston leave unfilled is the cavity's, until
inflow fills it again (Wylie & Streeter, *Fluid Transients in Systems*, 1993, section 8.2;
Bergant, Simpson & Tijsseling, J. Fluids Struct. 22, 2006, section 4.1). The oil's balance is
``C dp/dt = q_in - dV_chamber/dt + dV_cavity/dt``; the cavity takes its volume at constant
pressure, so the work done opening it against tank pressure is a state function,
``(p_t - p_v) V`` (:func:`cavity_energy`), and the ledger keeps closing. Why not a smooth bulk
modulus falling towards ``p_v`` (as Hopsan and AMESim model entrained air): a chamber's pressure
moves by megapascals per plant step, so a linearly-implicit step would jump through the soft
region; the cavity holds the floor exactly.
"""

from typing import NamedTuple

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import FluidParams
from excavator_env.plant.fluid import flow_potential


def cavity_energy(fluid: FluidParams, volume: Array) -> Array:
    """[J] work done opening vapour cavities of ``volume`` [m^3] against tank pressure: each
    cubic metre is oil not delivered at ``p_v``, so it is worth ``-phi(p_v)``
    (:func:`fluid.flow_potential`; ``p_t - p_v`` to 1e-5)."""
    return -jnp.sum(flow_potential(fluid, fluid.p_vapour - fluid.p_tank) * volume)


class ChamberIncrements(NamedTuple):
    """Chamber pressure increments ``d = alpha + beta d_sys`` [Pa] for a gallery increment."""

    alpha_a: Array
    beta_a: Array
    alpha_b: Array
    beta_b: Array


def chamber_increments(
    m_a: Array,
    m_b: Array,
    g_ab: Array,
    f_a: Array,
    f_b: Array,
    k_a: Array,
    k_b: Array,
    held_a: Array | bool = False,
    held_b: Array | bool = False,
    hold_a: Array | float = 0.0,
    hold_b: Array | float = 0.0,
) -> ChamberIncrements:
    """The two chambers of each cylinder, coupled by internal leakage ``g_ab`` [m^3/(s Pa)]:
    ``[m_a, -g_ab; -g_ab, m_b] d = f + k d_sys`` (flows [m^3/s], slopes [m^3/(s Pa)]), with a
    ``held`` chamber taking the increment ``hold`` [Pa] (to vapour pressure) instead of its row:
    its cavity takes up that row's balance (:func:`cavity_volume`). Arrays (3,)."""
    row_a, row_b = jnp.where(held_a, 1.0, m_a), jnp.where(held_b, 1.0, m_b)
    couple_a, couple_b = jnp.where(held_a, 0.0, g_ab), jnp.where(held_b, 0.0, g_ab)
    rhs_a, rhs_b = jnp.where(held_a, hold_a, f_a), jnp.where(held_b, hold_b, f_b)
    slope_a, slope_b = jnp.where(held_a, 0.0, k_a), jnp.where(held_b, 0.0, k_b)
    det = row_a * row_b - couple_a * couple_b
    return ChamberIncrements(
        alpha_a=(row_b * rhs_a + couple_a * rhs_b) / det,
        beta_a=(row_b * slope_a + couple_a * slope_b) / det,
        alpha_b=(row_a * rhs_b + couple_b * rhs_a) / det,
        beta_b=(row_a * slope_b + couple_b * slope_a) / det,
    )


def cavity_volume(held: Array, volume: Array, shortfall: Array, dt: float) -> Array:
    """[m^3] a chamber's cavity after a step: a held chamber's grows by the ``shortfall``
    [m^3/s], the volume its oil cannot follow (``m d - g_ab d_twin - f - k d_sys`` of its row); a
    free chamber's has been filled (its row carries ``-volume / dt``)."""
    return jnp.where(held, jnp.maximum(volume + shortfall * dt, 0.0), 0.0)


def chamber_rates(
    fluid: FluidParams, pressure: Array, cavity: Array, inflow: Array, capacitance: Array
) -> tuple[Array, Array]:
    """Continuous ``dp/dt`` [Pa/s] and ``d cavity/dt`` [m^3/s] of chambers with net ``inflow``
    [m^3/s] and ``capacitance`` [m^3/Pa]: a chamber holding a cavity, or at vapour pressure and
    still being emptied, stays at ``p_v`` while its cavity takes the balance. Arrays (3,)."""
    held = (cavity > 0.0) | ((pressure <= fluid.p_vapour) & (inflow < 0.0))
    return jnp.where(held, 0.0, inflow / capacitance), jnp.where(held, -inflow, 0.0)
