# One run (`excavator-gym simulate --config experiments/configs/flow_matching.yaml`); schema:
# experiments/config.py (RunConfig).
machine:
  name: jcb_micro
strategy: flow_matching
cycle: jcmas_digging
integrator:
  control_dt: 0.02
  sim_dt: 0.002
reward:
  tracking: 1.0
seed: 0
