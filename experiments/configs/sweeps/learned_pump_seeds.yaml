# learned_pump on jcb_micro from its shipped training config over three training seeds
# (docs/sweeps.md): the spread a seed makes. Each trial is one `excavator-gym train` run (about
# 10 minutes here); on Ray, ASHA stops a seed whose evaluations fall behind the others'.
#   excavator-gym sweep --config experiments/configs/sweeps/learned_pump_seeds.yaml --out runs/sweep_seeds
# Schema: experiments/sweeps/config.py.
base:
  kind: train
  config: ../train/learned/learned_pump_jcb_micro.yaml
seeds: [0, 1, 2]
metrics: [energy_J.input, tracking.rms_share_of_stroke, episode_return]
asha: {metric: episode_return, mode: max, grace_evaluations: 4, reduction_factor: 2.0}
