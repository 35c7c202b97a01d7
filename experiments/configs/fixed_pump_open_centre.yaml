# One run (`excavator-gym simulate --config experiments/configs/fixed_pump_open_centre.yaml`); schema:
# experiments/config.py (RunConfig).
machine:
  name: jcb_micro
strategy: fixed_pump_open_centre
cycle: jcmas_digging
integrator:
  control_dt: 0.02
  sim_dt: 0.002
reward:
  tracking: 1.0
seed: 0
