"""Oil properties at temperature and lumped control volumes (seeds 000/001 eq. 1)."""

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import FluidParams

_T_40, _T_100, _T_15 = 313.15, 373.15, 288.15  # [K] reference temperatures of the grade data
_WALTHER_SHIFT = 0.7  # [cSt] ASTM D341 constant for viscosities above 2 cSt


def kinematic_viscosity(fluid: FluidParams) -> Array:
    """[m^2/s] at the oil's temperature, by the Walther equation through the grade's 40 and 100 C.

    ASTM D341: ``log10 log10(nu + 0.7) = A - B log10 T`` with ``nu`` in cSt and ``T`` in K.
    """

    def walther(nu: float) -> Array:
        return jnp.log10(jnp.log10(nu * 1.0e6 + _WALTHER_SHIFT))

    slope = (walther(fluid.nu_40) - walther(fluid.nu_100)) / jnp.log10(_T_100 / _T_40)
    w = walther(fluid.nu_40) - slope * jnp.log10(fluid.temperature / _T_40)
    return (10.0 ** (10.0**w) - _WALTHER_SHIFT) * 1.0e-6


def density(fluid: FluidParams) -> Array:
    """[kg/m^3] at the oil's temperature: ``rho_15 / (1 + alpha (T - 15 C))``."""
    return fluid.density_15 / (1.0 + fluid.expansion * (fluid.temperature - _T_15))


def viscosity(fluid: FluidParams) -> Array:
    """[Pa s] dynamic viscosity at the oil's temperature."""
    return density(fluid) * kinematic_viscosity(fluid)


def capacitance(fluid: FluidParams, volume: Array) -> Array:
    """[m^3/Pa] hydraulic capacitance ``V / beta`` of oil in a rigid control volume.

    Pressure build-up, seeds 000/001 eq. 1 in volumetric form: ``dp/dt = beta/V (sum q - dV/dt)``;
    compliant walls add their own capacitance in parallel (:func:`hose.hose_capacitance`).
    """
    return volume / fluid.bulk_modulus


def compression_energy(fluid: FluidParams, capacity: Array, p_abs: Array) -> Array:
    """[J] elastic energy ``C p_g^2 / 2`` of a node of capacitance ``C`` [m^3/Pa] (p_g gauge)."""
    p_gauge = p_abs - fluid.p_tank
    return 0.5 * capacity * p_gauge * p_gauge
