# The shipped `learned_pump_valves` policy of casoli_9t, trained with PPO; it sets
# the EH pump's displacement and the three spools, the operator's spool commands observed.
# Made by `python experiments/retrain_shipped.py`, or `excavator-gym train --config THIS --out DIR`
# (DIR/best/ is what ships). Trained on jcmas_digging only; jcmas_levelling is held out.
# Schema: experiments/train_config.py (TrainConfig); unknown keys are errors.
env:
  machine: casoli_9t
  circuit: electro_hydraulic
  cycle: jcmas_digging
  action_mode: pump_valves
  integrator: {control_dt: 0.02, sim_dt: 0.002}
  # 0.2 x DESIGN.md's tracking term (session 30): at 1.0 the policy tracked at 0.51 % RMS, a
  # quarter of the budget, at 105.11 kJ; at 0.3 its best within it was 94.89 kJ at 1.31 %, at
  # 0.2 91.14 kJ at 1.88 %; at 0.15 most evaluations left the budget
  reward: {weights: {}, tracking: 0.2}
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
  # warm start: the PID's law, the operator's spools
  imitate: {teacher: pump_margin_pid, num_envs: 256, n_steps: 600, epochs: 20}
train:
  # 23 evaluation periods, as jcb_micro's (session 27): at 6.3 M steps the best within the budget
  # was 112.33 kJ; at 12.1 M, the last evaluation, 105.11 kJ at 0.51 % RMS
  total_steps: 12058624
  seed: 0
  num_envs: 1024
  eval_every: 524288   # [env steps] evaluation, TensorBoard and checkpoint cadence
