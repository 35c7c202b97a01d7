# rl-zoo3 hyperparameters for SAC on the task of ppo.yml beside this file:
#   python -m rl_zoo3.train --algo sac --env excavator_env/Excavator-v0 \
#     --gym-packages excavator_env --conf-file experiments/configs/rl_zoo3/sac.yml -f logs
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
  n_envs: 1
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[64, 64])"
