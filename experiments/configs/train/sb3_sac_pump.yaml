# stable-baselines3 SAC on the same task as jax_ppo_pump.yaml (off-policy: few envs, many
# gradient steps). Schema: experiments/train_config.py (TrainConfig).
env:
  machine: jcb_micro
  circuit: open_centre
  cycle: jcmas_digging
  action_mode: pump
  integrator: {control_dt: 0.02, sim_dt: 0.002}
  reward: {weights: {}, tracking: 1.0}
  randomisation: {start_offset: 700, start_noise: 0.0, payload_max: 0.0, temperature_range: 0.0}
algorithm:
  name: sb3_sac
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  hidden: [64, 64]
  activation: relu
train:
  total_steps: 200000
  seed: 0
  num_envs: 16
  eval_every: 50000
