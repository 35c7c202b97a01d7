"""Pump laws and the ideal bound: the PID design's margins, the laws' limits, inverse dynamics."""

import jax.numpy as jnp
import numpy as np
import pytest

from baselines.ideal_bound import _actuator_power, ideal_bound
from controllers import flow_matching, pressure_limit, pump_margin
from controllers.pump_margin_design import OPERATING_POINTS, linearise, margins, meets_targets
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.params import MACHINES, get_machine
from experiments.design_pump_margin_pid import flow_matching_limiter, report

CONTROL_DT = 0.02  # [s] the environments' and benchmark's control interval
FLOAT32_REL = 1e-6  # [-] one float32 evaluation against its closed form
LIMITER_RESIDUE = 1e-3  # [-] command left after ten filter times at the limit: exp(-10) ~ 5e-5
CLOSED_CYCLE_WORK = 0.01  # [-] net work over a cycle that returns to its start, share of gross
# (finite differences of the reference's velocity at 50 Hz)


@pytest.fixture(scope="module")
def linearisations():
    return {m: [linearise(get_machine(m), p) for p in OPERATING_POINTS] for m in MACHINES}


@pytest.mark.parametrize("machine_name", list(MACHINES))
def test_shipped_pid_gains_meet_the_margins_at_every_operating_point(linearisations, machine_name):
    params = pump_margin.default_params(get_machine(machine_name), machine_name)
    for point, lin in zip(OPERATING_POINTS, linearisations[machine_name], strict=True):
        found = margins(lin, params, CONTROL_DT)
        assert meets_targets(found), (point.name, found)
        assert 0.0 < lin.command < 1.0
    # the design script's own check, which it prints and exits on
    assert report(machine_name, params, "pump_margin_pid", CONTROL_DT, linearisations[machine_name])


@pytest.mark.parametrize("machine_name", list(MACHINES))
def test_flow_matching_limiter_meets_the_margins(linearisations, machine_name):
    params = flow_matching_limiter(get_machine(machine_name))
    for lin in linearisations[machine_name]:
        assert meets_targets(margins(lin, params, CONTROL_DT))


def test_the_margin_check_can_fail():
    """Ten times the designed gains lose the targets where fine metering makes the plant stiff."""
    machine = get_machine("jcb_micro")
    kp, ki, kd = pump_margin.DESIGNED_GAINS["jcb_micro"]
    params = pump_margin.params_for(machine, (10 * kp, 10 * ki, 10 * kd))
    assert not meets_targets(margins(linearise(machine, OPERATING_POINTS[0]), params, CONTROL_DT))


def test_pid_raises_the_command_below_its_margin_and_obeys_the_limiter():
    machine = get_machine("jcb_micro")
    params = pump_margin.default_params(machine, "jcb_micro")
    state = pump_margin.init(params)
    p_ls = machine.fluid.p_tank + 5e6
    spool = jnp.zeros(3)
    low = p_ls + 0.5 * params.margin
    command, state = pump_margin.update(params, state, low, p_ls, spool, CONTROL_DT)
    assert float(command) > 0.0
    for _ in range(200):
        command, state = pump_margin.update(params, state, low, p_ls, spool, CONTROL_DT)
    assert float(command) == pytest.approx(1.0)  # wound up against an unmet margin, clipped
    stalled = params.limiter.pressure_limit  # delivery at the limiter's zero, margin unmet
    for _ in range(round(10 * params.limiter.filter_time / CONTROL_DT)):
        command, state = pump_margin.update(params, state, stalled, stalled - 1e6, spool,
                                            CONTROL_DT)  # fmt: skip
    assert float(command) < LIMITER_RESIDUE


def test_the_pressure_limiter_filters_its_ceiling():
    """One sample at the limit only starts to close the ceiling (the filter's 0.2 s), so that a
    dead-headed gallery cannot make it chatter; held there, the ceiling closes."""
    params = pressure_limit.default_params(get_machine("casoli_9t"))
    ceiling = pressure_limit.update(
        params, pressure_limit.init(), params.pressure_limit, CONTROL_DT
    )
    one_sample = np.exp(-CONTROL_DT / params.filter_time)
    assert float(ceiling) == pytest.approx(one_sample, rel=FLOAT32_REL)
    below = params.pressure_limit - 2 * params.band
    assert float(pressure_limit.update(params, ceiling, below, CONTROL_DT)) > float(ceiling)


def test_flow_matching_follows_the_spools_and_trims_over_supply():
    machine = get_machine("casoli_9t")
    params = flow_matching.default_params(machine, "casoli_9t")
    state = flow_matching.init(params)
    p_ls = machine.fluid.p_tank + 8e6
    at_margin = p_ls + machine.ls.regulator.margin
    shut, _ = flow_matching.update(params, state, at_margin, p_ls, jnp.zeros(3), CONTROL_DT)
    assert float(shut) == 0.0
    half, _ = flow_matching.update(params, state, at_margin, p_ls, jnp.array([0.6, 0, 0]),
                                   CONTROL_DT)  # fmt: skip
    full, _ = flow_matching.update(params, state, at_margin, p_ls, jnp.ones(3), CONTROL_DT)
    assert 0.0 < float(half) < float(full) <= 1.0
    over = p_ls + params.excess + 2e6  # margin past the limiter's threshold: the cut grows
    command = full
    for _ in range(50):
        command, state = flow_matching.update(params, state, over, p_ls, jnp.ones(3), CONTROL_DT)
    assert float(command) < float(full)


@pytest.mark.parametrize("machine_name", list(MACHINES))
@pytest.mark.parametrize("cycle_name", ["jcmas_digging", "jcmas_levelling"])
def test_inverse_dynamics_does_no_net_work_over_a_closed_cycle(machine_name, cycle_name):
    """The cycles end where they start, at rest: the rod forces' net work is the change of the
    front's mechanical energy, zero; the bound (gross positive work) is the positive part."""
    machine = get_machine(machine_name)
    cycle = get_cycle(cycle_name, machine, CONTROL_DT)
    theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
    power = np.asarray(_actuator_power(machine.linkage, jnp.asarray(cycle.x_ref),
                                       jnp.asarray(cycle.v_ref), theta0, CONTROL_DT))  # fmt: skip
    gross = np.maximum(power, 0.0).sum() * CONTROL_DT
    assert abs(power.sum() * CONTROL_DT) < CLOSED_CYCLE_WORK * gross
    assert ideal_bound(machine, cycle)["input"] == pytest.approx(gross, rel=FLOAT32_REL)
