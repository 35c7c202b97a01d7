"""The environments: a functional JAX core (:mod:`.core`) and its Gymnasium and SB3 shells."""

from excavator_env.envs.core import EnvParams, EnvState, Excavator, default_params

ENV_ID = "excavator_env/Excavator-v0"

__all__ = ["ENV_ID", "EnvParams", "EnvState", "Excavator", "default_params"]
