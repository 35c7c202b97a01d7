# learned_pump on casoli_9t from its shipped training config over three training seeds
# (docs/sweeps.md, docs/learning.md): how far the training seed moves the shipped policy's
# digging input. Two seeds are one seed-batched jax_ppo program (about 10 minutes for two here).
#   excavator-gym sweep --config experiments/configs/sweeps/learned_pump_seeds_casoli_9t.yaml --out runs/sweep_seeds_casoli
# Schema: experiments/sweeps/config.py.
base:
  kind: train
  config: ../train/learned/learned_pump_casoli_9t.yaml
seeds: [0, 1, 2]
metrics: [energy_J.input, tracking.rms_share_of_stroke, tracking.max_share_of_stroke]
