"""Fixed-displacement gear pump with McCandlish-Dorey losses, driven by an ideal electric motor.

The loss model keeps standby losses (viscous drag torque at zero pressure) instead of an
efficiency ratio that vanishes at zero flow (physics.md section 6.2; OpenHydraulics
``MechanicalPumpLosses``, with ``D / (2 pi)`` per radian).
"""

from typing import NamedTuple

from jax import Array
from jax import numpy as jnp

from excavator_env.params.types import FluidParams, GearPumpParams
from excavator_env.plant.fluid import viscosity


class PumpOutput(NamedTuple):
    flow: Array  # [m^3/s] delivered flow
    dflow_dp: Array  # [m^3/(s Pa)] derivative of the delivered flow w.r.t. outlet pressure
    shaft_power: Array  # [W] mechanical input from the drive
    loss_power: Array  # [W] shaft power minus hydraulic output (volumetric + hydromechanical)


def gear_pump(
    pump: GearPumpParams,
    fluid: FluidParams,
    speed: Array,
    p_outlet: Array,
    fraction: Array | float = 1.0,
) -> PumpOutput:
    """Delivered flow and shaft power of the pump at shaft ``speed`` [rad/s] and outlet pressure.

    ``Q = x D omega / (2 pi) - C_s dp D / (2 pi mu)``;
    ``T = x D dp / (2 pi) + C_f |dp| D / (2 pi) + C_v mu omega D / (2 pi)``, with ``x`` the
    displacement fraction (1 for a fixed pump); losses scale with the full displacement ``D``, so
    a destroked variable pump keeps its standby losses.
    """
    d_rad = pump.displacement / (2.0 * jnp.pi)  # [m^3/rad]
    dp = p_outlet - fluid.p_tank
    mu = viscosity(fluid)
    slip_gain = pump.slip_coefficient * d_rad / mu
    flow = fraction * d_rad * speed - slip_gain * dp
    torque = fraction * d_rad * dp + pump.friction_coefficient * jnp.abs(dp) * d_rad
    torque = torque + pump.viscous_coefficient * mu * speed * d_rad
    shaft_power = torque * speed
    return PumpOutput(flow, -slip_gain * jnp.ones_like(flow), shaft_power, shaft_power - dp * flow)
