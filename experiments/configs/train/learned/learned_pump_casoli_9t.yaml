# The shipped `learned_pump` policy of casoli_9t, trained with PPO; it sets
# the EH pump's displacement; the operator moves the spools.
# Made by `python experiments/retrain_shipped.py`, or `excavator-gym train --config THIS --out DIR`
# (DIR/best/ is what ships). Trained on jcmas_digging only; jcmas_levelling is held out.
# Schema: experiments/train_config.py (TrainConfig); unknown keys are errors.
env:
  machine: casoli_9t
  circuit: electro_hydraulic
  cycle: jcmas_digging
  action_mode: pump
  integrator: {control_dt: 0.02, sim_dt: 0.002}
  # 0.3 x DESIGN.md's tracking term: at 1.0 the policy tracked at 1.1 % RMS, half the
  # budget, at 162 kJ
  reward: {weights: {}, tracking: 0.3}
  randomisation:
    start_offset: 700       # [control steps] of the cycle's ~800: every batch sees every phase
    start_noise: 0.0
    payload_max: 500.0      # [kg] estimate: a 0.28 m^3 bucket of soil at 1,800 kg/m^3
    temperature_range: 10.0  # [K] +- around the machine's oil temperature [estimate: a working day]
algorithm:
  name: jax_ppo
  n_steps: 32          # [control steps] per env per iteration
  n_epochs: 4
  n_minibatches: 8
  learning_rate: 1.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  hidden: [64, 64]
  activation: tanh
  log_std_init: -2.0
  reward_scale: 0.1
  # warm start: the tuned PID's law (set point and gains), with 3 DAgger rounds (session 25).
  # Cloned from the PID's own episodes alone, the memoryless actor under-supplied the spools
  # (the designed PID's clone: 169.0 kJ at 6.1 % RMS, the PID itself 157.6 kJ at 1.2 %); with the
  # rounds it evaluates as its teacher does (157.1 kJ at 1.2 %). Random motions (session 16)
  # left out: from the same warm start PPO raised the input every evaluation with them
  # (docs/learning.md)
  imitate: {teacher: tuned_pump_margin_pid, num_envs: 256, n_steps: 600, epochs: 20,
            dagger_rounds: 3}
train:
  total_steps: 6291456  # 24 evaluation periods
  seed: 0
  num_envs: 1024
  eval_every: 262144   # [env steps] evaluation, TensorBoard and checkpoint cadence
