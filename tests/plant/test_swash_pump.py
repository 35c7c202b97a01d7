"""Swash-plate pump pieces against their closed forms (seed 003 eqs. 6-9, the regulator divider)."""

import jax.numpy as jnp
import numpy as np
import pytest

from excavator_env.params.sets import bench_two_sections
from excavator_env.plant import flow_sharing, swash_pump

AVERAGE_RTOL = 1e-4  # numerical average over 20,000 piston angles vs the closed form
SLOPE_RTOL = 1e-2  # central differences on a 0.001 grid against the analytic slope
SHARING_RTOL = 0.05  # the compensators' 0.1 MPa spring gradient over a ~1.7 MPa metering drop
LOAD_INDEPENDENCE = 0.01  # a 7 MPa load rise on a compensated section: the spring's droop only


def test_mean_pressure_torque_is_the_average_over_the_delivery_half_turn():
    pump = bench_two_sections.parameters().ls.pump
    p, alpha = 15.0e6, 0.2
    theta = np.linspace(0.0, 2.0 * np.pi, 20000, endpoint=False)
    # seed 003 eqs. 6-9 per piston, pressurised on the delivery half (0 < theta < pi)
    lever = (
        pump.pitch_radius * np.sin(theta) - pump.pivot_offset + pump.swash_offset * np.sin(alpha)
    ) / np.cos(alpha)
    force = -p * pump.piston_area * (np.sin(theta) > 0) / np.cos(alpha)
    expected = pump.n_pistons * np.mean(force * lever)
    torque, per_pa = swash_pump.pressure_torque(pump, p, jnp.asarray(alpha))
    assert float(torque) == pytest.approx(expected, rel=AVERAGE_RTOL)
    assert float(per_pa) * p == pytest.approx(float(torque))


def test_control_divider_spans_vent_to_delivery_with_a_consistent_slope():
    pump = bench_two_sections.parameters().ls.pump
    travel = jnp.linspace(-0.3, 0.3, 601)
    fraction, slope = swash_pump.control_fraction(pump, travel)
    assert float(fraction[0]) == 0.0 and float(fraction[-1]) == 1.0
    assert float(swash_pump.control_fraction(pump, jnp.asarray(0.0))[0]) == pytest.approx(0.5)
    assert np.all(np.diff(np.asarray(fraction)) >= 0.0)
    numeric = np.gradient(np.asarray(fraction), np.asarray(travel))
    inside = np.abs(np.asarray(travel)) < 0.9 * pump.underlap
    np.testing.assert_allclose(np.asarray(slope)[inside], numeric[inside], rtol=SLOPE_RTOL)


def test_compensated_sections_share_flow_by_opening_whatever_their_loads():
    block = bench_two_sections.parameters().ls.sections
    opening = jnp.array([0.6, 0.3])
    p_pump, p_ls = 17.0e6, 15.0e6
    low = flow_sharing.section_flow(block, opening, p_pump, p_ls, jnp.array([15.0e6, 5.0e6]), 5e4)
    high = flow_sharing.section_flow(block, opening, p_pump, p_ls, jnp.array([15.0e6, 12.0e6]), 5e4)
    ratio = float(low.flow[0] / low.flow[1])
    assert ratio == pytest.approx(2.0, rel=SHARING_RTOL)
    # the lower load's compensator takes up the difference: its flow barely moves
    assert float(high.flow[1]) == pytest.approx(float(low.flow[1]), rel=LOAD_INDEPENDENCE)
    assert float(high.opening[1]) > float(low.opening[1])
