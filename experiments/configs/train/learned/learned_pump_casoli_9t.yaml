# The shipped `learned_pump` policy of casoli_9t, trained with PPO; it sets
# the EH pump's displacement; the operator moves the spools.
# Made by `python experiments/retrain_shipped.py`, or `excavator-gym train --config THIS --out DIR`
# (DIR/best/ is what ships). Trained on jcmas_digging and random motions; jcmas_levelling
# is never trained on (held out).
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
  # a share of the envs follow random reference motions (excavator_env/envs/motions.py) instead of
  # the cycle: digging alone left the held-out levelling outside the tracking budget (docs/learning.md)
  motions: {share: 0.5, count: 64, pace_max: 1.25, move_probability: 0.6, seed: 0}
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
  # warm start: the PID's law as designed (2.0 MPa, designed gains), as on jcb_micro. Imitating
  # the PID at its tuned constant under-supplies the spools (34 kJ at 9.5 % RMS alone, set point
  # tuned) and the seed decided where PPO recovered to: on plant 341a5e588b346eb8 seeds 0, 1, 2
  # kept 186.2, 144.7 and 129.3 kJ within the budget from the set point alone tuned, seed 2
  # 202.7 kJ from the set point and gains tuned
  imitate: {teacher: pump_margin_pid, num_envs: 256, n_steps: 600, epochs: 20}
train:
  total_steps: 6291456  # 12 evaluation periods
  seed: 0
  num_envs: 1024
  eval_every: 524288   # [env steps] evaluation, TensorBoard and checkpoint cadence
