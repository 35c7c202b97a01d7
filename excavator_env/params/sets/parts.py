"""Building blocks shared by the machine parameter sets."""

from jax import numpy as jnp

from excavator_env.params.types import FluidParams, HoseParams

P_ATM = 1.013e5  # [Pa] absolute tank (atmospheric) pressure


def vg46_oil(temperature: float) -> FluidParams:
    """ISO VG 46 mineral hydraulic oil held at ``temperature`` [K], as every set uses it."""
    return FluidParams(
        temperature=temperature,
        nu_40=46.0e-6,  # [m^2/s] ISO VG 46 [V: physics.md 3.3]
        nu_100=6.8e-6,  # [m^2/s] VG 46 with VI ~ 100 [V: physics.md 3.3]
        density_15=875.0,  # [kg/m^3] [estimate] VG 46 mineral oils list 0.87-0.88 g/ml at 15 C
        expansion=7.0e-4,  # [1/K] [estimate] mineral oil, 6.5-7.5e-4 1/K
        # [estimate] seed 000's 1.7 GPa mineral oil with a trace of entrained air; hose walls add
        # their compliance (HoseParams.wall_modulus), so lines come out at 0.5-1 GPa (physics 3.3)
        bulk_modulus=1.5e9,  # [Pa]
        p_tank=P_ATM,  # [Pa]
        p_vapour=1.0e3,  # [Pa] [estimate] mineral oil at 50 C is far below 1 kPa
    )


def hoses(
    diameter: list[float], length: list[float], zeta: list[float], wall_modulus: float = 1.0e9
) -> HoseParams:
    """Rubber hydraulic hoses of the given bores [m], lengths [m] and local losses [-].

    Roughness 1e-4 [estimate: smooth rubber bore, ISO hose]; ``wall_modulus`` [Pa] 1 GPa by
    default [estimate: 1-wire braid, ~1 % volume growth per 10 MPa].
    """
    return HoseParams(
        diameter=jnp.array(diameter),
        length=jnp.array(length),
        roughness=jnp.full(len(diameter), 1.0e-4),
        zeta=jnp.array(zeta),
        wall_modulus=jnp.full(len(diameter), wall_modulus),
    )


def exact_geometry(scale: float) -> dict[str, object]:
    """Pin coordinates [m] of the eXact electric arm (github xuexianlim/eXactMPC,
    ``excavatorConstants.m`` and ``simulation.m``; physics.md 3.1), every length times ``scale``:
    the public template of a backhoe front, as :class:`LinkageParams` fields."""
    return {
        "boom_cyl_base": scale * jnp.array([0.135, -0.264]),
        "boom_cyl_rod": scale * jnp.array([1.025, 0.278]),
        "arm_cyl_base": scale * jnp.array([0.977, 0.737]),
        "boom_length": scale * jnp.array(2.050),
        "arm_cyl_rod": scale * jnp.array([-0.251, 0.158]),
        "bucket_cyl_base": scale * jnp.array([-0.134, 0.320]),
        "link_pivot": scale * jnp.array([0.880, 0.0]),
        "arm_length": scale * jnp.array(1.050),
        "bucket_link_pin": scale * jnp.array([-0.014, 0.164]),
        "bucket_tip": scale * jnp.array([0.567, 0.0]),
        "link_arm_length": scale * jnp.array(0.240),
        "link_bucket_length": scale * jnp.array(0.240),
        "cylinder_min_length": scale * jnp.array([0.905, 1.046, 0.840]),
        "cylinder_stroke": scale * jnp.array([0.400, 0.510, 0.420]),
        "com": scale * jnp.array([[1.025, 0.384], [0.225, 0.227], [0.289, 0.166]]),
        "ground_y": scale * -0.957,
    }
