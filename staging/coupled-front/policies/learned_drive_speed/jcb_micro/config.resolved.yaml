algorithm:
  activation: tanh
  actor_sees_phase: true
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.99
  hidden:
  - 64
  - 64
  imitate:
    dagger_rounds: 0
    epochs: 20
    n_steps: 600
    num_envs: 256
    teacher: tuned_drive_speed
  learning_rate: 0.0003
  log_std_init: -2.0
  max_grad_norm: 0.5
  n_epochs: 4
  n_minibatches: 8
  n_steps: 32
  name: jax_ppo
  reward_scale: 0.1
  vf_coef: 0.5
env:
  action_mode: pump
  circuit: open_centre
  cycle: jcmas_digging
  integrator:
    control_dt: 0.02
    sim_dt: 0.002
  machine: jcb_micro
  motions:
    count: 64
    move_probability: 0.6
    pace_max: 1.25
    seed: 0
    share: 0.5
  randomisation:
    payload_max: 50.0
    start_noise: 0.0
    start_offset: 700
    temperature_range: 10.0
  reward:
    tracking: 1.0
    weights: {}
train:
  eval_every: 524288
  num_envs: 1024
  seed: 0
  total_steps: 6291456
