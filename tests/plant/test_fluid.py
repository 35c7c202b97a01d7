"""Oil properties at temperature (Walther / ASTM D341) and lumped compliance."""

import equinox as eqx
import jax.numpy as jnp
import pytest

from excavator_env.params import get_machine
from excavator_env.plant.fluid import capacitance, density, kinematic_viscosity
from excavator_env.plant.hose import hose_capacitance, hose_volume

GRADE_RTOL = 1e-5  # the Walther line passes through the grade's two points, up to float32
WALTHER_50C_RTOL = 0.05  # physics.md 3.3 quotes "about 30 cSt" for VG 46 at 50 C
SERIES_RTOL = 1e-6  # float32 rounding of a closed formula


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
