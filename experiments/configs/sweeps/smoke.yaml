# The smoke sweep CI runs on both backends (docs/sweeps.md): 4 trials of the fixed pump and open
# centre on jcb_micro digging, the drive's nominal speed (traced: one vmapped program per step
# size) against the physics step (static: a program each). Schema: experiments/sweeps/config.py.
#   excavator-gym sweep --config experiments/configs/sweeps/smoke.yaml --out runs/sweep_smoke
base:
  kind: run
  config: ../fixed_pump_open_centre.yaml
axes:
  machine.params.drive.speed_nominal: {grid: [110.0, 125.0]}  # [rad/s] about 1,050 and 1,190 r/min
  integrator.sim_dt: {grid: [0.002, 0.004]}  # [s]
metrics: [energy_J.input, tracking.rms_share_of_stroke, energy_J.pav]
