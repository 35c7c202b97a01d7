"""Every circuit's continuous right-hand side (the reference solve's model) on both machines.

Two checks of ``rhs`` that need no integration, in float64 at one state away from every switch
(front and swash plate moving, spools open, no cavity): its powers close the energy balance
instantaneously, a moving piston included (the oil's flow potential and compression energy are
an exact pair, ``plant.fluid.flow_potential``), and it is the limit of the fixed step,
``(step(s, dt) - s) / dt -> rhs(s)``, in every state and every power, so the reference and the
fixed step integrate one model."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from excavator_env.circuits import electro_hydraulic, load_sensing, open_centre
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.energy import LOSS_KEYS
from excavator_env.params import MACHINES, get_machine
from excavator_env.rollout import as_float64
from tests.conftest import CONTROL_DT

CIRCUITS = {
    "open_centre": open_centre,
    "load_sensing": load_sensing,
    "electro_hydraulic": electro_hydraulic,
}
BALANCE_RTOL = 1e-9  # [-] of input: float64 rounding of about ten power terms
LIMIT_DT = 1e-9  # [s] the step's size for its limit: its O(dt) terms (a plate accelerating at
# 2e4 rad/s^2 moves its rate by 2e-5 rad/s) and float64 rounding over dt (1e-16 of a pressure
# over 1e-9 s, 1e-7 of a chamber's rate) both stay well below the bound
# [-] of each entry's scale: (step - s) / dt - rhs = O(dt) times the state's second derivative
LIMIT_RTOL = 1e-3


def _moving_state(circuit, machine):
    """A state mid-move: the front at the digging cycle's start pose with joint rates, the
    pump delivering against a gallery above the loads, spools open, the plate stroking."""
    cycle = get_cycle("jcmas_digging", machine, CONTROL_DT)
    theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
    state = circuit.initial_state(machine, theta0)
    p_load = jnp.max(state.p_a)
    moved = {
        "omega": jnp.array([0.05, -0.08, 0.1]),
        "spool": jnp.array([0.5, -0.3, 0.2]),
        "p_sys": p_load + 2.0e6,
        "p_a": state.p_a + 0.5e6,
        "p_b": state.p_b + 0.3e6,
    }
    if circuit is not open_centre:
        alpha_max = machine.ls.pump.alpha_max
        moved |= {"alpha": 0.4 * alpha_max, "rate": 0.5, "alpha_set": 0.5 * alpha_max}
    for name, value in moved.items():
        state = eqx.tree_at(lambda s, n=name: getattr(s, n), state, jnp.asarray(value))
    command = circuit.Command(spool=jnp.array([0.6, -0.2, 0.1]), speed=machine.drive.speed_nominal)
    if circuit is not open_centre:
        command = command._replace(displacement=0.6)
    return as_float64(state), as_float64(command)


@pytest.fixture(scope="module")
def cases():
    """(machine, circuit) -> (rhs derivative, rhs powers, d/dt of the state functions along
    rhs, the step's (s' - s) / dt, the step's energies / dt)."""
    out = {}
    with jax.enable_x64(True):
        for machine_name in MACHINES:
            machine = as_float64(get_machine(machine_name))
            for name, circuit in CIRCUITS.items():
                state, command = _moving_state(circuit, machine)

                @jax.jit
                def evaluate(machine, state, command, circuit=circuit):
                    derivative, powers = circuit.rhs(machine, state, command)
                    _, rates = jax.jvp(
                        lambda s: circuit.state_energies(machine, s), (state,), (derivative,)
                    )
                    stepped, energies = circuit.step(machine, state, command, LIMIT_DT)
                    difference = jax.tree.map(lambda a, b: (a - b) / LIMIT_DT, stepped, state)
                    after = circuit.state_energies(machine, stepped)
                    before = circuit.state_energies(machine, state)
                    step_powers = {k: v / LIMIT_DT for k, v in energies.items()}
                    step_powers |= {k: (after[k] - before[k]) / LIMIT_DT for k in after}
                    return derivative, powers, rates, difference, step_powers

                out[(machine_name, name)] = jax.device_get(evaluate(machine, state, command))
    return out


@pytest.mark.parametrize("circuit", CIRCUITS)
@pytest.mark.parametrize("machine_name", MACHINES)
def test_rhs_powers_close_the_energy_balance(cases, machine_name, circuit):
    """input = losses + d/dt (work potential + stored energy), from the rhs."""
    _, powers, rates, _, _ = cases[(machine_name, circuit)]
    spent = sum(float(powers.get(key, 0.0)) for key in LOSS_KEYS) + sum(
        float(v) for v in rates.values()
    )
    assert float(powers["input"]) > 0.0
    gap = float(powers["input"]) - spent
    assert abs(gap) < BALANCE_RTOL * float(powers["input"]), gap


@pytest.mark.parametrize("circuit", CIRCUITS)
@pytest.mark.parametrize("machine_name", MACHINES)
def test_fixed_step_tends_to_the_rhs(cases, machine_name, circuit):
    """Every state's rate and every power of the step approach the rhs's as dt -> 0."""
    derivative, powers, rates, difference, step_powers = cases[(machine_name, circuit)]
    for field in derivative.__dataclass_fields__:
        want = np.asarray(getattr(derivative, field))
        got = np.asarray(getattr(difference, field))
        scale = max(float(np.max(np.abs(want))), 1e-12)
        assert np.max(np.abs(got - want)) <= LIMIT_RTOL * scale, (field, got, want)
    continuous = {**{k: powers[k] for k in ("input", *LOSS_KEYS) if k in powers}, **rates}
    for key, want in continuous.items():
        scale = LIMIT_RTOL * max(abs(float(want)), float(powers["input"]))
        assert abs(float(step_powers[key]) - float(want)) <= scale, (key, step_powers[key], want)
