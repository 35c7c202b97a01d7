# stable-baselines3 PPO on the same task as jax_ppo_pump.yaml, at the same hyperparameters.
# Schema: experiments/train_config.py (TrainConfig).
env:
  machine: jcb_micro
  circuit: open_centre
  cycle: jcmas_digging
  action_mode: pump
  integrator: {control_dt: 0.02, sim_dt: 0.002}
  reward: {weights: {}, tracking: 1.0}
  randomisation: {start_offset: 700, start_noise: 0.0, payload_max: 0.0, temperature_range: 0.0}
algorithm:
  name: sb3_ppo
  n_steps: 32
  batch_size: 4096     # n_steps x num_envs / 8 minibatches
  n_epochs: 4
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  hidden: [64, 64]
  activation: tanh
  log_std_init: -0.5
train:
  total_steps: 1000000
  seed: 0
  num_envs: 1024
  eval_every: 262144
