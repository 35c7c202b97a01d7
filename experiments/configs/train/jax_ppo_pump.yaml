# PPO (experiments/trainers/jax_ppo.py) on jcb_micro's open-centre drive speed: the agent sets
# the speed, the operator moves the spools (`excavator-gym train --config THIS --out DIR`).
# Schema: experiments/train_config.py (TrainConfig); unknown keys are errors.
env:
  machine: jcb_micro
  circuit: open_centre
  cycle: jcmas_digging
  action_mode: pump
  integrator: {control_dt: 0.02, sim_dt: 0.002}
  reward: {weights: {}, tracking: 1.0}     # minus the input energy, DESIGN.md's tracking term
  randomisation: {start_offset: 700, start_noise: 0.0, payload_max: 0.0, temperature_range: 0.0}
algorithm:
  name: jax_ppo
  n_steps: 32          # [control steps] per env per iteration
  n_epochs: 4
  n_minibatches: 8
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
  reward_scale: 0.1
train:
  total_steps: 5000000
  seed: 0
  num_envs: 1024
  eval_every: 262144   # [env steps] evaluation, TensorBoard and checkpoint cadence
