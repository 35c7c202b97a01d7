# The pump_margin_pid law's margin set point and gain scale against input energy and tracking on
# both machines, digging (docs/sweeps.md): 200 trials, all traced values, so one vmapped program.
# tuned_pump_margin_pid tunes both, the gain scale up to the margin loop's stability limit (about
# 2.35); 3 lies beyond it (python experiments/sweep_tuned_check.py DIR compares them). Schema:
# experiments/sweeps/config.py.
#   excavator-gym sweep --config experiments/configs/sweeps/pid_margin_gains.yaml --out runs/sweep_pid
base:
  kind: run
  config: ../pump_margin_pid.yaml
axes:
  machine.name: {grid: [jcb_micro, casoli_9t]}
  controller.params.margin:  # [Pa] the set point, 0.8 to 2.0 MPa in 0.05 MPa steps
    grid: [0.8e6, 0.85e6, 0.9e6, 0.95e6, 1.0e6, 1.05e6, 1.1e6, 1.15e6, 1.2e6, 1.25e6, 1.3e6,
           1.35e6, 1.4e6, 1.45e6, 1.5e6, 1.55e6, 1.6e6, 1.65e6, 1.7e6, 1.75e6, 1.8e6, 1.85e6,
           1.9e6, 1.95e6, 2.0e6]
  controller.gain_scale: {grid: [0.5, 1.0, 2.0, 3.0]}  # [-] on the designed kp, ki, kd
metrics: [energy_J.input, tracking.rms_share_of_stroke, tracking.max_share_of_stroke]
