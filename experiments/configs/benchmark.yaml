# The default benchmark (`excavator-gym benchmark`): every baseline, the flow-matching reference,
# the tuned constants (tuned on digging, replayed on levelling: baselines/tuned.py), the learned
# policies (trained on digging, levelling held out: baselines/learned.py), the oracles (the best
# schedule of each channel found knowing the cycle: baselines/oracle.py) and the ideal bound, on
# both machines and both JCMAS cycles. Schema: experiments/config.py
# (BenchmarkConfig); unknown keys are errors.
machines: [jcb_micro, casoli_9t]
strategies:
  - fixed_pump_open_centre   # baseline: fixed pump, open centre, PAV
  - classic_load_sensing     # baseline: hydromechanical LS pump, flow-sharing block
  - pump_margin_pid          # baseline: EH pump, PID on the measured margin
  - flow_matching            # reference: EH pump from the operator's flow demand
  - tuned_drive_speed        # reference: open centre at its best constant drive speed
  - tuned_load_sensing       # reference: LS pump at its best constant margin spring
  - tuned_pump_margin_pid    # reference: the PID at its best constant margin set point
  - learned_pump             # learned: a policy sets the EH pump's displacement
  - learned_pump_valves      # learned: a policy sets the displacement and the spools
  - learned_drive_speed      # learned: a policy sets the open-centre drive speed
  - oracle_pump              # oracle: the EH displacement schedule found knowing the cycle
  - oracle_pump_valves       # oracle: displacement and spool-gain schedules
  - oracle_drive_speed       # oracle: the open-centre drive-speed schedule
  - ideal_bound              # bound: gross positive actuator work, lossless supply
cycles: [jcmas_digging, jcmas_levelling]
integrator:
  control_dt: 0.02   # [s] operator and pump laws
  sim_dt: 0.002      # [s] plant step (converged: tests/test_excavator_circuits.py)
operator: {}         # the machines' default gains
reward:              # the environment's reward, reported as each run's episode_return
  weights: {}        # 1 on every category the input splits into: minus the input
  tracking: 1.0
seeds: [0]           # every run is deterministic: the policies run their mean action
