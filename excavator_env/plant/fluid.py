"""Oil properties and lumped control volumes (seeds 000/001 eq. 1)."""

from jax import Array

from excavator_env.params.types import FluidParams


def capacitance(fluid: FluidParams, volume: Array) -> Array:
    """[m^3/Pa] hydraulic capacitance ``V / beta_e`` of a control volume.

    Pressure build-up, seeds 000/001 eq. 1 in volumetric form: ``dp/dt = beta/V (sum q - dV/dt)``.
    """
    return volume / fluid.bulk_modulus


def compression_energy(fluid: FluidParams, volume: Array, p_abs: Array) -> Array:
    """[J] elastic energy stored in compressed oil, ``V p_g^2 / (2 beta)`` (p_g gauge pressure)."""
    p_gauge = p_abs - fluid.p_tank
    return 0.5 * volume * p_gauge * p_gauge / fluid.bulk_modulus
