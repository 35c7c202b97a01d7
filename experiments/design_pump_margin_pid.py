"""Design the ``pump_margin_pid`` gains per machine and print the margins at every operating point.

A grid search over ``(kp, ki, kd)``: among the gains whose loop (PID, one sample of delay, ZOH,
the linearised pump side; :mod:`controllers.pump_margin_design`) meets 6 dB and 45 deg at every
operating point of ``OPERATING_POINTS``, keep the one with the fastest slowest crossover (the
worst-case bandwidth of margin regulation). Paste the printed gains into
``controllers/pump_margin.DESIGNED_GAINS``; the script then prints the margins of the shipped
gains and of ``flow_matching``'s over-supply limiter, and exits non-zero if any misses a
target (the tests check the same).

    python experiments/design_pump_margin_pid.py [--control-dt 0.02]
"""

import argparse
import itertools

import equinox as eqx
import numpy as np

from controllers import flow_matching, pump_margin
from controllers.pump_margin import MarginPidParams
from controllers.pump_margin_design import (
    GAIN_MARGIN_DB,
    OPERATING_POINTS,
    PHASE_MARGIN_DEG,
    linearise,
    margins,
    meets_targets,
)
from excavator_env.params import MACHINES, MachineParams, get_machine

KP_GRID = (0.0, 5e-8, 1e-7, 2e-7, 4e-7)  # [1/Pa] per unit command
KI_GRID = tuple(np.geomspace(5e-7, 2e-5, 17))  # [1/(Pa s)] per unit command
KD_GRID = (0.0, 1e-9, 3e-9, 1e-8)  # [s/Pa] per unit command


def design(machine_name: str, lins: list, control_dt: float) -> tuple[float, float, float]:
    """The chosen gains (3 significant digits) for the machine's linearisations ``lins`` (one per
    operating point)."""
    machine = get_machine(machine_name)
    best, best_bandwidth = None, -np.inf
    for gains in itertools.product(KP_GRID, KI_GRID, KD_GRID):
        params = pump_margin.params_for(machine, gains)
        found = [margins(lin, params, control_dt) for lin in lins]
        if all(meets_targets(m) for m in found):
            bandwidth = min(m.crossover for m in found)
            if bandwidth > best_bandwidth:
                best, best_bandwidth = tuple(float(f"{g:.3g}") for g in gains), bandwidth
    if best is None:
        raise SystemExit(f"{machine_name}: no gains on the grid meet the targets")
    return best


def report(
    machine_name: str, params: MarginPidParams, label: str, control_dt: float, lins: list
) -> bool:
    """Print the margins of ``params`` at each operating point's linearisation in ``lins``; True
    if all meet the targets."""
    print(f"{machine_name}, {label}: kp {params.kp:.3g} 1/Pa, ki {params.ki:.3g} 1/(Pa s), "
          f"kd {params.kd:.3g} s/Pa, schedule floor {params.schedule_floor}, "
          f"control_dt {control_dt} s")  # fmt: skip
    print(f"  {'point':12s} {'command':>8s} {'GM [dB]':>8s} {'PM [deg]':>9s} {'wc [rad/s]':>11s}")
    ok = True
    for point, lin in zip(OPERATING_POINTS, lins, strict=True):
        m = margins(lin, params, control_dt)
        ok &= meets_targets(m)
        print(f"  {point.name:12s} {lin.command:8.3f} {m.gain_db:8.1f} {m.phase_deg:9.1f} "
              f"{m.crossover:11.2f}{'' if meets_targets(m) else '  FAILS'}")  # fmt: skip
    return ok


def flow_matching_limiter(machine: MachineParams) -> MarginPidParams:
    """The over-supply limiter of ``flow_matching`` as the PID analysis sees it: I only, not
    scheduled (a schedule factor of 1 at every command)."""
    params = pump_margin.params_for(machine, (0.0, flow_matching.LIMITER_GAIN, 0.0))
    return eqx.tree_at(lambda p: p.schedule_floor, params, 1.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--control-dt", type=float, default=0.02)
    args = parser.parse_args()
    print(f"targets: gain margin >= {GAIN_MARGIN_DB} dB, phase margin >= {PHASE_MARGIN_DEG} deg")
    ok = True
    for name in MACHINES:
        machine = get_machine(name)
        lins = [linearise(machine, point) for point in OPERATING_POINTS]
        gains = design(name, lins, args.control_dt)
        print(f"{name}: designed {gains}, shipped {pump_margin.DESIGNED_GAINS.get(name)}")
        shipped = pump_margin.default_params(machine, name)
        ok &= report(name, shipped, "pump_margin_pid", args.control_dt, lins)
        limiter = flow_matching_limiter(machine)
        ok &= report(name, limiter, "flow_matching limiter", args.control_dt, lins)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
