"""Calibrate the jcb_micro vector to seed 004 Table 5 on ``jcmas_digging`` (never levelling).

Fits the five parameters of :data:`excavator_env.calibration.CALIBRATION_VECTOR` by bounded least
squares on the loss shares (pump, PAV, valves, hoses, actuators) and the total input, prints the
fit and each parameter's sensitivity (error change per 10 % of its range), writes it as JSON.

    python experiments/calibrate_jcb_micro.py --out calibration.json
"""

import argparse
import json

import jax
import numpy as np
from jax import numpy as jnp
from scipy.optimize import least_squares

from controllers import operator
from excavator_env.calibration import CALIBRATION_VECTOR, apply_vector, bounds
from excavator_env.circuits import open_centre
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.params.sets import jcb_micro
from excavator_env.rollout import simulate_cycle

TARGET_INPUT = 28936.0  # [J] seed 004 Table 5, total input
TARGET_SHARES = {  # [-] seed 004 Table 5, shares of total input
    "pump": 0.3221,
    "pav": 0.2022,
    "valves": 0.3782,
    "hoses": 0.0898,
    "actuators": 0.0239,
}
SHARE_TOLERANCE = 3.0  # [pp] issue 2 acceptance: every share within 3 points of Table 5
INPUT_TOLERANCE = 0.10  # [-] issue 2 acceptance: total input within 10 % of Table 5
CONTROL_DT = 0.02  # [s]
N_SUBSTEPS = 10  # sim_dt = 2 ms, the default


def make_evaluator():
    """A jitted, vmapped map from calibration vectors (n, 4) to (input [J], shares (n, 5))."""
    base = jcb_micro.parameters()
    cycle = get_cycle("jcmas_digging", base, CONTROL_DT)
    theta0 = jnp.asarray(inverse_kinematics(base.linkage, cycle.waypoints[0]))
    x_ref, v_ref = jnp.asarray(cycle.x_ref), jnp.asarray(cycle.v_ref)

    def one(vector):
        machine = apply_vector(base, vector)
        _, ledger, _ = simulate_cycle(
            open_centre, machine, operator.default_params(machine), x_ref, v_ref, theta0,
            machine.drive.speed_nominal, CONTROL_DT, N_SUBSTEPS,
        )  # fmt: skip
        shares = jnp.stack([ledger[k] / ledger["input"] for k in TARGET_SHARES])
        return ledger["input"], shares

    return jax.jit(jax.vmap(one))


def residuals(total: np.ndarray, shares: np.ndarray) -> np.ndarray:
    """Share and input errors, each in units of its acceptance tolerance (|r| < 1 passes)."""
    target = np.array(list(TARGET_SHARES.values()))
    share_err = 100.0 * (shares - target) / SHARE_TOLERANCE
    input_err = (total / TARGET_INPUT - 1.0) / INPUT_TOLERANCE
    return np.concatenate([share_err, input_err[..., None]], axis=-1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="calibration.json")
    args = parser.parse_args()
    evaluate = make_evaluator()
    lower, upper = bounds()
    span = upper - lower
    # each parameter is fitted as its fraction of the way from its lower to its upper bound
    start = (np.array([jcb_micro.CALIBRATED[p.name] for p in CALIBRATION_VECTOR]) - lower) / span
    step = 1e-2  # [-] finite-difference step, 1 % of each parameter's range

    def fun_and_jac(u):
        batch = lower + span * np.vstack([u] + [u + step * e for e in np.eye(len(u))])
        total, shares = evaluate(jnp.asarray(batch, dtype=jnp.float32))
        res = residuals(np.asarray(total, np.float64), np.asarray(shares, np.float64))
        return res[0], ((res[1:] - res[0]) / step).T

    fit = least_squares(
        lambda u: fun_and_jac(u)[0], np.clip(start, 0.0, 1.0 - step),
        jac=lambda u: fun_and_jac(u)[1], bounds=(0.0, 1.0 - step), max_nfev=60,
    )  # fmt: skip
    res, jac = fun_and_jac(fit.x)
    values = lower + span * fit.x
    total, shares = evaluate(jnp.asarray(values[None], dtype=jnp.float32))
    print("fitted vector:")
    for p, v in zip(CALIBRATION_VECTOR, values, strict=True):
        print(f"  {p.name:28s} = {v:.6g} {p.unit}  (bounds {p.lower:.4g}..{p.upper:.4g})")
    print(f"total input {float(total[0]):.0f} J (target {TARGET_INPUT:.0f} J)")
    print("share       model    seed   error [pp]")
    for i, key in enumerate(TARGET_SHARES):
        model, seed = 100 * float(shares[0, i]), 100 * TARGET_SHARES[key]
        print(f"  {key:10s} {model:6.2f}  {seed:6.2f}  {model - seed:+6.2f}")
    print("sensitivity: change of (error / tolerance) per 10 % of each parameter's range")
    names = [*TARGET_SHARES, "input"]
    for p, column in zip(CALIBRATION_VECTOR, 0.1 * jac.T, strict=True):
        print(
            f"  {p.name:28s} "
            + " ".join(f"{n}={c:+.2f}" for n, c in zip(names, column, strict=True))
        )
    with open(args.out, "w") as fh:
        json.dump(
            {
                "vector": {
                    p.name: float(v) for p, v in zip(CALIBRATION_VECTOR, values, strict=True)
                },
                "input_J": float(total[0]),
                "shares": {k: float(shares[0, i]) for i, k in enumerate(TARGET_SHARES)},
                "residuals": res.tolist(),
            },
            fh,
            indent=2,
        )


if __name__ == "__main__":
    main()
