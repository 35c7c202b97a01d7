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


def flow_potential(fluid: FluidParams, p_gauge: Array) -> Array:
    """[J/m^3] energy a unit volume of oil carries through a port at ``p_gauge`` [Pa, gauge]:
    ``phi = beta expm1(p_g / beta) = p_g + p_g^2 / (2 beta) + ...``, the flow work plus the
    compression energy the oil brings with it.

    Why not ``p_g`` alone: the balance ``C dp/dt = q - dV/dt`` (:func:`capacitance`) with a port
    flux ``p_g q`` and stored energy ``C p_g^2 / 2`` misses ``p_g^2 / 2 dC/dt`` whenever a piston
    moves, ``p_g / 2 beta`` of its power. A flux ``phi q`` with stored energy ``C Psi``
    (:func:`compression_energy`) closes for any ``C = V / beta + C_wall`` only if ``Psi' = phi``
    and ``phi' - 1 = phi / beta``; the solution is ``phi`` above, the enthalpy flux of a liquid of
    constant bulk modulus (seeds 000/001 eq. 1 define ``beta = rho dp/drho``; constant, it gives
    ``rho = rho_0 exp(p / beta)``). docs/model.md derives it.
    """
    return fluid.bulk_modulus * jnp.expm1(p_gauge / fluid.bulk_modulus)


def compression_energy(fluid: FluidParams, capacity: Array, p_abs: Array) -> Array:
    """[J] elastic energy ``C Psi(p_g)`` of a node of capacitance ``C`` [m^3/Pa] (p_g gauge), with
    ``Psi = beta^2 (expm1(u) - u) = p_g^2 / 2 (1 + u/3 + ...)``, ``u = p_g / beta``: the energy
    pair of :func:`flow_potential`, ``Psi' = phi``.

    The series to ``u^4`` (its first dropped term is ``u^5 / 2520``, 1e-11 at 40 MPa) because
    ``expm1(u) - u`` cancels in float32 at the pressures of a standby.
    """
    p_gauge = p_abs - fluid.p_tank
    u = p_gauge / fluid.bulk_modulus
    series = 1.0 + u * (1.0 / 3.0 + u * (1.0 / 12.0 + u * (1.0 / 60.0 + u / 360.0)))
    return 0.5 * capacity * p_gauge * p_gauge * series
