"""Swash-plate pump pieces against their closed forms (seed 003 eqs. 6-9, the regulator divider)."""

import jax.numpy as jnp
import numpy as np
import pytest

from excavator_env.params import get_machine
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


PLATE_RTOL = 1e-6  # float32 rounding of a few terms; tanh(rate / stick_rate) is 1 to 1e-200
STOP_PENETRATION = 1e-4  # [rad] the contact's budget: 3e-4 of the stroke (swash_pump comment)


@pytest.mark.parametrize("machine_name", ["jcb_micro", "casoli_9t"])
def test_continuous_plate_slides_as_the_step_and_stops_within_its_budget(machine_name):
    """``plate_rates``: sliding well above the stick band it is seed 003 eq. 11 exactly; pressed
    into the zero stop by the largest destroking torque (delivery at the cut-off on the control
    piston and on the pistons, no spring), the contact holds it within ``STOP_PENETRATION``."""
    machine = get_machine(machine_name)
    pump, fr = machine.ls.pump, machine.ls.pump.friction
    rate, torque = jnp.asarray(0.5), jnp.asarray(3.0 * fr.static)
    alpha_dot, accel = swash_pump.plate_rates(pump, jnp.asarray(0.1), rate, torque)
    slip = swash_pump.karnopp_slip_torque(fr, rate, jnp.asarray(1.0))
    expected = (torque - fr.viscous * rate - slip) / pump.inertia
    assert float(alpha_dot) == float(rate)
    assert float(accel) == pytest.approx(float(expected), rel=PLATE_RTOL)
    cutoff = machine.ls.regulator.cutoff
    pistons, _ = swash_pump.pressure_torque(pump, cutoff, jnp.asarray(0.0))
    largest = pump.actuator_area * pump.actuator_arm * cutoff - pistons
    _, pushed_back = swash_pump.plate_rates(
        pump, jnp.asarray(-STOP_PENETRATION), jnp.asarray(0.0), -largest
    )
    assert float(pushed_back) > 0.0
