"""What fails when the plant step grows past 2 ms (issue 15 item 1): which ledger category, when
in the cycle, and which linearised modes the step gets wrong there.

For every machine x circuit (its default strategy, ``jcmas_digging``) the cycle runs at each
``sim_dt`` of ``STEPS_MS``; each coarse step is scored against half of it by DESIGN.md section
3's convergence bound (:func:`excavator_env.energy.agreement_shares`, a share >= 1 fails). For
the 4 ms run the script finds the one-second window where the worst category's difference from
2 ms grows most, and the gallery pressure's RMS difference per window. At that window's middle
it takes the plant state of the 2 ms run and, in float64, the eigenvalues ``mu`` of the
continuous right-hand side's Jacobian (forward-mode autodiff) and those of one fixed step's
Jacobian, ``lambda``; each continuous mode is matched to the step mode whose eigenvector is
closest, and the step's mode is written as the rate it integrates, ``log(lambda) / dt``, beside
``mu``: a step that resolves a mode gives back ``mu``.

    python experiments/step_convergence.py --out benchmarks/step_convergence.json
    python experiments/step_convergence.py --modes-at jcb_micro load_sensing 7.3
"""

import argparse
import json
from pathlib import Path

import jax
import numpy as np
from jax import numpy as jnp
from jax.flatten_util import ravel_pytree

from baselines import DEFAULT_STRATEGY
from excavator_env.energy import agreement_shares
from excavator_env.params import MACHINES
from excavator_env.rollout import as_float64, simulate_cycle
from experiments.benchmark import run_batch
from experiments.config import RunConfig
from experiments.simulate import tracking_inputs

CONTROL_DT = 0.02  # [s]
CIRCUITS = ("open_centre", "load_sensing", "electro_hydraulic")
STEPS_MS = (1.0, 2.0, 2.5, 4.0, 5.0)  # [ms] each coarse one is scored against its half
COARSE_MS = 4.0  # [ms] the step whose failure is located in time and analysed
WINDOW_S = 1.0  # [s] the windows the difference is located in
REPORTED_HZ = 3.0  # [Hz] continuous modes reported: oscillating faster than this, or growing
GROWTH_FLOOR = 1e-3  # [1/s] growing: faster than this
FASTEST = 2e4  # [1/s] modes beyond this (chamber and hose stiffness) are left out: no step
# resolves them, and an L-stable treatment only has to damp them
# [state units] each state's typical magnitude, so that a mode's leading states are the ones it
# moves by a large share of their own range (not of their value, which may be zero)
TYPICAL = {
    "theta": 1.0, "omega": 0.3, "p_a": 1e7, "p_b": 1e7, "p_sys": 1e7, "spool": 1.0, "pav": 1.0,
    "z": 1e-4, "speed": 100.0, "alpha": 0.3, "rate": 30.0, "alpha_set": 0.3, "cavity_a": 1e-6,
    "cavity_b": 1e-6,
}  # fmt: skip


def _config(machine: str, circuit: str, sim_ms: float) -> RunConfig:
    return RunConfig(machine={"name": machine}, strategy=DEFAULT_STRATEGY[circuit],
                     cycle="jcmas_digging", integrator={"sim_dt": sim_ms * 1e-3})  # fmt: skip


def cycle_runs(circuit: str) -> dict:
    """(machine, sim_ms) -> the run of ``circuit`` (both machines in one program per step)."""
    runs = {}
    for sim_ms in STEPS_MS:
        batch = run_batch([_config(m, circuit, sim_ms) for m in MACHINES])
        runs.update({(m, sim_ms): run for m, run in zip(MACHINES, batch, strict=True)})
    return runs


def locate(coarse, fine, key: str) -> dict:
    """Where in the cycle ``coarse`` departs from ``fine`` in category ``key``."""
    n = len(coarse.series["x"])
    per = round(WINDOW_S / CONTROL_DT)
    starts = np.arange(0, n, per)
    gap = coarse.series[f"energy_{key}"] - fine.series[f"energy_{key}"]
    windows = np.add.reduceat(gap, starts)
    worst = int(np.argmax(np.abs(windows)))
    dp = coarse.series["p_pump"] - fine.series["p_pump"]
    return {
        "window_s": [worst * WINDOW_S, (worst + 1) * WINDOW_S],
        "window_gap_J": float(windows[worst]),
        "total_gap_J": float(gap.sum()),
        "p_pump_rms_gap_MPa_per_window": [
            round(float(np.sqrt(np.mean(dp[s : s + per] ** 2))) / 1e6, 3) for s in starts
        ],
    }


def modes(machine: str, circuit_name: str, t: float) -> dict:
    """The continuous modes at ``t`` [s] of the 2 ms run, each beside what each step makes of
    it, and each step's spectral radius there (above 1: the linearised step grows, as it does
    across a hard switch)."""
    inputs = tracking_inputs(_config(machine, circuit_name, 2.0))
    k = round(t / CONTROL_DT)
    state, _, series = simulate_cycle(
        inputs.circuit, inputs.machine, inputs.operator, jnp.asarray(inputs.cycle.x_ref[:k]),
        jnp.asarray(inputs.cycle.v_ref[:k]), inputs.theta0, inputs.speed, CONTROL_DT, 10,
        inputs.pump_law, inputs.pump_params,
    )  # fmt: skip
    circuit = inputs.circuit
    command = circuit.Command(spool=series["spool_cmd"][-1], speed=inputs.speed)
    if circuit_name == "electro_hydraulic":  # the law's set point, held
        command = command._replace(displacement=state.alpha_set / inputs.machine.ls.pump.alpha_max)
    names = [
        f"{field}[{i}]" if np.ndim(value) else field
        for field, value in vars(state).items()
        for i in range(max(np.size(value), 1))
    ]
    scale = np.array([TYPICAL[name.split("[")[0]] for name in names])
    with jax.enable_x64(True):
        params, state, command = as_float64((inputs.machine, state, command))
        flat, unravel = ravel_pytree(state)

        def jacobian(fn):
            return np.asarray(jax.jacfwd(lambda y: ravel_pytree(fn(unravel(y))[0])[0])(flat))

        mu, vectors = np.linalg.eig(jacobian(lambda s: circuit.rhs(params, s, command)))
        steps = {
            sim_ms: np.linalg.eig(
                jacobian(lambda s, h=sim_ms * 1e-3: circuit.step(params, s, command, h))
            )
            for sim_ms in STEPS_MS
        }
    out = []
    for i in np.argsort(-mu.real):
        value = mu[i]
        hz = abs(value.imag) / (2.0 * np.pi)
        if value.imag < 0.0 or abs(value) > FASTEST:
            continue  # one of each conjugate pair
        if hz < REPORTED_HZ and value.real <= GROWTH_FLOOR:
            continue
        shape = vectors[:, i] / scale
        shape /= np.linalg.norm(shape)
        row = {
            "real_per_s": float(value.real),
            "hz": float(hz),
            "leading_states": [names[j] for j in np.argsort(-np.abs(shape))[:3]],
            "steps": {},
        }
        for sim_ms, (lam, step_vectors) in steps.items():
            scaled = step_vectors / scale[:, None]
            scaled /= np.linalg.norm(scaled, axis=0)
            overlap = np.abs(np.conj(shape) @ scaled)
            j = int(np.argmax(overlap))
            rate = complex(np.log(complex(lam[j])) / (sim_ms * 1e-3)) if lam[j] != 0 else None
            row["steps"][f"{sim_ms:g}"] = {
                "real_per_s": None if rate is None else rate.real,
                "hz": None if rate is None else abs(rate.imag) / (2.0 * np.pi),
                "overlap": float(overlap[j]),
            }
        out.append(row)
    radius = {f"{ms:g}": float(np.max(np.abs(lam))) for ms, (lam, _) in steps.items()}
    return {"modes": out, "step_spectral_radius": radius}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path)
    parser.add_argument(
        "--modes-at", nargs=3, metavar=("MACHINE", "CIRCUIT", "T"),
        help="print the modes at T [s] of that case's 2 ms run, and stop",
    )  # fmt: skip
    args = parser.parse_args()
    if args.modes_at:
        machine, circuit, t = args.modes_at
        print(json.dumps(modes(machine, circuit, float(t)), indent=2))
        return
    if args.out is None:
        parser.error("--out is required")
    record = {"cycle": "jcmas_digging", "control_dt": CONTROL_DT, "steps_ms": STEPS_MS,
              "coarse_ms": COARSE_MS, "cases": {}}  # fmt: skip
    for circuit in CIRCUITS:
        runs = cycle_runs(circuit)
        for machine in MACHINES:
            ledgers = {f"{ms:g}": runs[(machine, ms)].ledger for ms in STEPS_MS}
            scores = {
                f"{ms:g}_vs_{ms / 2:g}": agreement_shares(
                    runs[(machine, ms)].ledger, runs[(machine, ms / 2)].ledger
                )
                for ms in STEPS_MS
                if ms / 2 in STEPS_MS
            }
            coarse = scores[f"{COARSE_MS:g}_vs_{COARSE_MS / 2:g}"]
            worst = max(coarse, key=coarse.get)
            where = locate(runs[(machine, COARSE_MS)], runs[(machine, COARSE_MS / 2)], worst)
            middle = 0.5 * sum(where["window_s"])
            case = f"{machine}/{circuit}"
            record["cases"][case] = {
                "ledgers_J": ledgers,
                "shares_of_bound": scores,
                "worst_category": worst,
                "where": where,
                "modes_at_s": middle,
                **modes(machine, circuit, middle),
            }
            worst_of = {k: f"{max(v.values()):.2f} ({max(v, key=v.get)})"
                        for k, v in scores.items()}  # fmt: skip
            print(case, worst_of, f"worst window {where['window_s']} s")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
