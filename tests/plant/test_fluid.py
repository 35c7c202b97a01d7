"""Oil properties at temperature (Walther / ASTM D341), lumped compliance, and the energy pair
of flow potential and compression energy."""

import equinox as eqx
import jax
import jax.numpy as jnp
import pytest

from excavator_env.params import get_machine
from excavator_env.plant.fluid import (
    capacitance,
    compression_energy,
    density,
    flow_potential,
    kinematic_viscosity,
)
from excavator_env.plant.hose import hose_capacitance, hose_volume
from excavator_env.rollout import as_float64

GRADE_RTOL = 1e-5  # the Walther line passes through the grade's two points, up to float32
WALTHER_50C_RTOL = 0.05  # physics.md 3.3 quotes "about 30 cSt" for VG 46 at 50 C
SERIES_RTOL = 1e-6  # float32 rounding of a closed formula
# [-] of the piston power: float64 rounding plus the compression energy's series, truncated at
# u^4 (its first dropped term in the derivative is u^5 / 720, 1e-11 at 30 MPa)
CHAMBER_BALANCE_RTOL = 1e-9
FIRST_ORDER_RTOL = 1e-3  # [-] u / 2 at 1.5 MPa, the first neglected term of phi ~ p_g


def _at(fluid, celsius):
    return eqx.tree_at(lambda f: f.temperature, fluid, 273.15 + celsius)


def test_viscosity_passes_the_grade_points_and_falls_with_temperature():
    fluid = get_machine("jcb_micro").fluid
    nu = {t: float(kinematic_viscosity(_at(fluid, t))) for t in (20, 40, 50, 100)}
    assert nu[40] == pytest.approx(fluid.nu_40, rel=GRADE_RTOL)
    assert nu[100] == pytest.approx(fluid.nu_100, rel=GRADE_RTOL)
    assert nu[50] == pytest.approx(30.0e-6, rel=WALTHER_50C_RTOL)
    assert nu[20] > nu[40] > nu[50] > nu[100]
    assert float(density(_at(fluid, 15))) == pytest.approx(fluid.density_15)
    assert float(density(_at(fluid, 60))) < fluid.density_15


def test_hose_wall_compliance_adds_in_series_with_the_oil():
    machine = get_machine("jcb_micro")
    fluid, hose = machine.fluid, machine.lines.work_lines_a
    beta = 1.0 / (1.0 / fluid.bulk_modulus + 1.0 / hose.wall_modulus)
    expected = hose_volume(hose) / beta
    assert jnp.allclose(hose_capacitance(fluid, hose), expected, rtol=SERIES_RTOL)
    assert jnp.all(hose_capacitance(fluid, hose) > capacitance(fluid, hose_volume(hose)))


@pytest.mark.parametrize("p_gauge", [-0.09e6, 1.5e6, 30.0e6])
def test_a_moving_piston_chamber_balances_with_the_flow_potential(p_gauge):
    """d/dt (C Psi(p)) = phi(p) q - p dV/dt for C dp/dt = q - dV/dt, C = V / beta + C_wall: the
    flux and stored energy are an exact pair, so a moving piston leaves no residual."""
    with jax.enable_x64(True):
        fluid = as_float64(get_machine("jcb_micro").fluid)
        c_wall, q, volume_rate = 2.0e-13, 3.0e-4, -1.2e-3  # [m^3/Pa], [m^3/s], [m^3/s]
        volume = jnp.asarray(1.0e-3)  # [m^3]
        p_abs = jnp.asarray(p_gauge + fluid.p_tank)

        def stored(volume, p_abs):
            return compression_energy(fluid, capacitance(fluid, volume) + c_wall, p_abs)

        c = capacitance(fluid, volume) + c_wall
        p_rate = (q - volume_rate) / c
        _, rate = jax.jvp(stored, (volume, p_abs), (jnp.asarray(volume_rate), p_rate))
        flux = flow_potential(fluid, p_gauge) * q - p_gauge * volume_rate
        assert float(rate) == pytest.approx(
            float(flux), abs=CHAMBER_BALANCE_RTOL * abs(p_gauge * volume_rate)
        )


def test_flow_potential_is_the_pressure_to_first_order():
    fluid = get_machine("jcb_micro").fluid
    p_gauge = 1.5e6
    assert float(flow_potential(fluid, p_gauge)) == pytest.approx(p_gauge, rel=FIRST_ORDER_RTOL)
    assert float(flow_potential(fluid, p_gauge)) > p_gauge  # the oil brings its compression energy
    c = capacitance(fluid, 1.0e-3)
    half_c_p2 = 0.5 * float(c) * p_gauge**2
    energy = float(compression_energy(fluid, c, p_gauge + fluid.p_tank))
    assert energy == pytest.approx(half_c_p2, rel=FIRST_ORDER_RTOL)
