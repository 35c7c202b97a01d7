# rl-zoo3 hyperparameters for PPO on the drive speed of jcb_micro's open centre (the task of
# experiments/configs/train/jax_ppo_pump.yaml):
#   python -m rl_zoo3.train --algo ppo --env excavator_env/Excavator-v0 \
#     --gym-packages excavator_env --conf-file experiments/configs/rl_zoo3/ppo.yml -f logs
# rl-zoo3 runs single envs in a DummyVecEnv (about 1,000 steps/s here); `excavator-gym train`
# with sb3_ppo runs the same algorithm on the batched ExcavatorVecEnv.
excavator_env/Excavator-v0:
  env_kwargs:
    machine: jcb_micro
    circuit: open_centre
    cycle: jcmas_digging
    action_mode: pump
  normalize: true
  # each episode's ledger [J] into rl-zoo3's monitor CSV and, averaged, into TensorBoard
  monitor_kwargs: "dict(info_keywords=('ledger/input', 'ledger/pump', 'ledger/pav', 'ledger/prv', 'ledger/valves', 'ledger/compensators', 'ledger/hoses', 'ledger/actuators', 'ledger/actuator_work', 'ledger/fluid_stored', 'ledger/residual'))"
  callback: excavator_env.envs.sb3.LedgerCallback
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_steps: 256
  batch_size: 256
  n_epochs: 4
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-0.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
