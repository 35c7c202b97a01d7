# The shipped `learned_pump_valves` policy of jcb_micro, trained with PPO; it sets
# the EH pump's displacement and the three spools, the operator's spool commands observed.
# Made by `python experiments/retrain_shipped.py`, or `excavator-gym train --config THIS --out DIR`
# (DIR/best/ is what ships). Trained on jcmas_digging only; jcmas_levelling is held out.
# Schema: experiments/train_config.py (TrainConfig); unknown keys are errors.
env:
  machine: jcb_micro
  circuit: electro_hydraulic
  cycle: jcmas_digging
  action_mode: pump_valves
  integrator: {control_dt: 0.02, sim_dt: 0.002}
  # 1.25 x DESIGN.md's tracking term (session 40): at 1.0 the spools let the policy trade
  # tracking for input until it left the budget after 1.6 M steps (15.5 kJ at 2.01 % RMS); at 2
  # its best within it was 13.48 kJ at 1.75 %, at 1.5 13.14 kJ at 1.76 % (11.0 M steps; 13.37 kJ
  # at 1.58 % on the passive slopes), at 1.25 13.06 kJ at 1.57 % (9.7 M steps)
  reward: {weights: {}, tracking: 1.25}
  randomisation:
    start_offset: 700       # [control steps] of the cycle's ~800: every batch sees every phase
    start_noise: 0.0
    payload_max: 50.0      # [kg] estimate: a 0.025 m^3 bucket of soil at 1,800 kg/m^3, heaped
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
  # 23 evaluation periods (session 27): at 6.3 M steps, session 15's length, the input was still
  # falling (14.98 kJ at 0.6 % RMS on session 27's host); the best within the budget came at the
  # 23rd, 13.48 kJ at 1.75 %, and the 24th left the budget (2.08 %)
  total_steps: 12058624
  seed: 0
  num_envs: 1024
  # [env steps] evaluation, TensorBoard and checkpoint cadence: every 8 iterations, since the
  # input falls fastest where the RMS nears the budget (session 40: 13.08 kJ at 1.86 % at 9.96 M
  # steps, 12.80 kJ at 2.33 % at 10.49 M); evaluating does not change the training
  eval_every: 262144
