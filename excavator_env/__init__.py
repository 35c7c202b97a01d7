"""excavator-gym: a JAX model of a hydraulic excavator front with a closed energy ledger.

Importing the package registers the Gymnasium environment ``excavator_env/Excavator-v0``
(single: ``gym.make``; batched: ``gym.make_vec(..., vectorization_mode="vector_entry_point")``).
"""

import gymnasium as gym

__version__ = "0.1.0"

if "excavator_env/Excavator-v0" not in gym.registry:
    gym.register(
        id="excavator_env/Excavator-v0",
        entry_point="excavator_env.envs.gym_env:ExcavatorEnv",
        vector_entry_point="excavator_env.envs.gym_env:ExcavatorVectorEnv",
        disable_env_checker=True,  # tests run Gymnasium's and SB3's checkers explicitly
    )
