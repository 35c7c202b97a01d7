"""Where the ~3 Hz input-power swing of casoli_9t on open centre digging comes from: the
machine's own mode, the operator's loop, or the numerics.

    python experiments/oscillation.py --out benchmarks/oscillation_casoli_9t.json

Four experiments on ``casoli_9t`` / ``open_centre`` / ``jcmas_digging`` (the benchmark's run):

1. **The swing.** The input power per control interval, band-passed around the swing
   (``BAND``), in the windows where the benchmark's power plot swings: its peak frequency and
   amplitude.
2. **Numerics.** The same closed loop at ``sim_dt`` / 2 and / 4. A numerical oscillation moves
   with the step; a physical one does not.
3. **The machine.** The plant's right-hand side (``open_centre.rhs``) linearised at the states
   the run passes through in the windows, spools and drive held: the frequency and damping
   ratio of each oscillatory mode below ``MODE_CEILING``.
4. **The operator.** The run's own spool commands played back open loop (which reproduces the
   closed loop), then played back low-passed below the swing (``SMOOTH_HZ``): if the swing
   survives smooth spools, the machine rings by itself; if it goes, the operator's loop makes
   it. And the closed loop with the operator's gains halved.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree
from scipy import signal

from excavator_env.circuits import open_centre
from excavator_env.integrate import n_substeps
from excavator_env.rollout import simulate_open_loop
from experiments.config import RunConfig
from experiments.simulate import run_simulation, tracking_inputs

SCHEMA = "excavator-gym/oscillation/v1"
RUN = {"machine": {"name": "casoli_9t"}, "circuit": "open_centre", "cycle": "jcmas_digging"}
WINDOWS = ((6.0, 9.5), (14.0, 16.0))  # [s] where the benchmark's power plot swings
BAND = (1.5, 6.0)  # [Hz] band-pass around the swing (the cycle's own content is below 1 Hz)
SMOOTH_HZ = 1.0  # [Hz] low-pass of the played-back spools, well below the swing
MODE_CEILING = 20.0  # [Hz] modes above are the oil columns' and bristles', not a 3 Hz swing
LINEARISE_EVERY = 0.5  # [s] spacing of the linearisation points inside each window
FILTER_ORDER = 4  # Butterworth order of the band-pass and the spool low-pass
PARTICIPANTS = 4  # states reported per mode, by participation
JOINTS = ("boom", "arm", "bucket")


def _config(**sections: dict) -> RunConfig:
    """The benchmark's run with the given config sections replaced."""
    return RunConfig.model_validate({**RUN, **sections})


def closed_loop_power(config: RunConfig) -> np.ndarray:
    """[W] mean input power of each control interval of the configured closed-loop run."""
    run = run_simulation(config)
    return run.series["energy_input"] / config.integrator.control_dt


def swing(power: np.ndarray, control_dt: float) -> list[dict]:
    """Peak frequency [Hz] and amplitude [W] (sqrt 2 x RMS of the band-passed power) in each
    window."""
    fs = 1.0 / control_dt
    sos = signal.butter(FILTER_ORDER, BAND, btype="bandpass", fs=fs, output="sos")
    band = signal.sosfiltfilt(sos, power)
    found = []
    for start, end in WINDOWS:
        part = slice(int(start * fs), int(end * fs))
        freqs, psd = signal.periodogram(band[part], fs=fs, window="hann")
        found.append({"window_s": [start, end], "peak_hz": float(freqs[np.argmax(psd)]),
                      "amplitude_W": float(np.sqrt(2.0) * np.std(band[part]))})  # fmt: skip
    return found


def state_names(state) -> list[str]:
    """The name of each entry of ``ravel_pytree(state)``: field, and joint where per actuator."""
    names = []
    for field in dataclasses.fields(state):
        size = int(np.size(getattr(state, field.name)))
        names += [field.name] if size == 1 else [f"{field.name}_{JOINTS[i]}" for i in range(size)]
    return names


def modes(machine, state, command, ceiling: float = MODE_CEILING) -> list[dict]:
    """Frequency [Hz], damping ratio and the states that take part most (participation factors,
    which do not depend on the states' units) of each oscillatory mode of the linearised
    open-centre plant below ``ceiling`` [Hz], at ``state`` with ``command`` held."""
    flat, unravel = ravel_pytree(state)

    def field(y):
        return ravel_pytree(open_centre.rhs(machine, unravel(y), command)[0])[0]

    jacobian = np.asarray(jax.jacfwd(field)(flat), dtype=np.float64)
    eig, right = np.linalg.eig(jacobian)
    left = np.linalg.inv(right)  # rows: left eigenvectors, normalised so left @ right = I
    names = state_names(state)
    found = []
    for i in np.flatnonzero((eig.imag > 0) & (np.abs(eig) / (2 * np.pi) < ceiling)):
        share = np.abs(right[:, i] * left[i, :])
        share = share / share.sum()
        top = np.argsort(share)[::-1][:PARTICIPANTS]
        found.append(
            {
                "frequency_hz": float(abs(eig[i]) / (2 * np.pi)),
                "damping_ratio": float(-eig[i].real / abs(eig[i])),
                "participation": {names[k]: round(float(share[k]), 3) for k in top},
            }
        )
    return sorted(found, key=lambda m: m["frequency_hz"])


_simulate_open_loop = jax.jit(simulate_open_loop, static_argnums=(0, 4, 5))


def playback(machine, theta0, speed, spool, control_dt, sim_dt) -> tuple[object, np.ndarray]:
    """The spool schedule ``spool`` (n, 3) played open loop from the cycle's start: the plant
    state after each control interval (leading axis n) and its mean input power [W]."""
    state0 = open_centre.initial_state(machine, theta0)
    commands = open_centre.Command(spool=jnp.asarray(spool), speed=jnp.full(len(spool), speed))
    _, _, series = _simulate_open_loop(
        open_centre, machine, state0, commands, sim_dt, n_substeps(control_dt, sim_dt)
    )
    return series["state"], np.asarray(series["ledger_step"]["input"]) / control_dt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    base = _config()
    control_dt, sim_dt = base.integrator.control_dt, base.integrator.sim_dt
    report: dict = {"schema": SCHEMA, "run": RUN, "control_dt": control_dt, "sim_dt": sim_dt,
                    "band_hz": BAND, "smooth_hz": SMOOTH_HZ}  # fmt: skip

    closed = run_simulation(base)
    closed_power = closed.series["energy_input"] / control_dt
    report["closed_loop"] = swing(closed_power, control_dt)
    report["numerics"] = {
        f"sim_dt/{k}": swing(
            closed_loop_power(_config(integrator={"sim_dt": sim_dt / k})), control_dt
        )
        for k in (2, 4)
    }
    inp = tracking_inputs(base)
    speed = float(inp.speed)
    spool = np.asarray(closed.series["spool_cmd"])
    states, replay_power = playback(inp.machine, inp.theta0, speed, spool, control_dt, sim_dt)
    report["playback_matches_closed_loop_W"] = float(np.max(np.abs(replay_power - closed_power)))
    sos = signal.butter(FILTER_ORDER, SMOOTH_HZ, fs=1.0 / control_dt, output="sos")
    smooth = signal.sosfiltfilt(sos, spool, axis=0)
    _, smooth_power = playback(inp.machine, inp.theta0, speed, smooth, control_dt, sim_dt)
    report["playback_smooth_spools"] = swing(smooth_power, control_dt)

    gains = {"gain": float(inp.operator.gain[0]) / 2,
             "integral_gain": float(inp.operator.integral_gain[0]) / 2}  # fmt: skip
    report["operator_gains_halved"] = swing(closed_loop_power(_config(operator=gains)), control_dt)

    points = []
    for start, end in WINDOWS:
        for t in np.arange(start, end + 1e-9, LINEARISE_EVERY):
            k = round(float(t) / control_dt)
            state = jax.tree.map(lambda leaf, k=k: leaf[k], states)
            command = open_centre.Command(spool=jnp.asarray(spool[k]), speed=jnp.asarray(speed))
            points.append({"t_s": float(t), "modes": modes(inp.machine, state, command),
                           "p_a_MPa": (np.asarray(state.p_a) / 1e6).round(2).tolist(),
                           "p_b_MPa": (np.asarray(state.p_b) / 1e6).round(2).tolist()})  # fmt: skip
    report["linearised_plant"] = points
    with open(args.out, "w") as fh:
        json.dump(report, fh, indent=2)
    print(json.dumps({k: v for k, v in report.items() if k != "linearised_plant"}, indent=1))
    for p in points:
        for m in p["modes"]:
            head = f"t {p['t_s']:5.1f} s: {m['frequency_hz']:5.2f} Hz"
            print(head, f"zeta {m['damping_ratio']:.3f}", m["participation"])
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
