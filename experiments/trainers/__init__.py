"""Trainers behind ``excavator-gym train``: ``jax_ppo`` (the functional core, pure JAX) and the
stable-baselines3 ones (``sb3_ppo``, ``sb3_sac``; torch lives only there). Each writes the one
checkpoint format of :mod:`controllers.policy`."""
