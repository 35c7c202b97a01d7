"""Find the oracles (baselines/oracle.py) by CMA-ES and write ``baselines/oracles.json``.

    python experiments/oracles.py --out baselines/oracles.json            # every oracle
    python experiments/oracles.py --only oracle_pump/jcb_micro/jcmas_digging --generations 80

Per oracle x machine x cycle, the searches run side by side, one compiled program evaluating
all their candidates at once (a vmap of the env's own episode): CMA-ES (``cma``, bounds [0, 1]
on every knot) from the baseline's commands, from the tuned constant's and from a random
schedule, never from a learned trace; ``oracle_pump_valves`` also starts from ``oracle_pump``'s
schedule with the operator's spools, so it is found after it. The objective is the input
energy over the baseline's, plus :data:`PENALTY` per unit of relative excess over the tracking
budget and per terminated episode; the result is the best candidate within the budget over all
starts, with the best of each start (the spread). Why CMA-ES rather than gradients through the
plant: the budget is a max over the cycle and the plant switches (relief, checks, cavitation,
the pressure cut-off), so the objective is not smooth in the schedule, and a derivative-free
search over a few dozen knots is robust to that.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial

import jax
import numpy as np
from jax import numpy as jnp

from baselines import ORACLES, STRATEGIES
from baselines.oracle import (
    OPERATOR_GAIN_KNOT,
    ORACLE_FILE,
    ORACLE_METHOD,
    ORACLE_SCHEMA,
    PUMP_KNOTS,
    SCHEDULE_KNOTS,
    interpolation,
    schedule_episode,
    schedule_table,
)  # fmt: skip
from baselines.tuned import TRACKING_BUDGET
from excavator_env.envs.core import EnvParams, Excavator, speed_fraction
from excavator_env.fingerprint import code_fingerprint
from excavator_env.params import MACHINES, get_machine
from experiments.config import IntegratorSection, RunConfig
from experiments.simulate import run_simulation, tracking_inputs

CYCLES = ("jcmas_digging", "jcmas_levelling")
CONTROL_DT = IntegratorSection().control_dt  # [s] the benchmark's defaults, which replay them
SIM_DT = IntegratorSection().sim_dt  # [s]
SEARCH_MARGIN = 2e-3  # [-] of the budget: the benchmark replays a schedule batched otherwise
# than the search scored it (about 2e-4 apart), and the replay must stay inside the budget
PENALTY = 10.0  # [-] per unit of relative budget excess: any excess costs more than it saves
SIGMA_FROM_LAW = 0.15  # [-] CMA-ES step size from a law's schedule: a fifth of the knots' range
SIGMA_RANDOM = 0.3  # [-] from a random schedule
PUMP_REFINE = 0.2  # [-] of the step size on the pump knots from the pump oracle's schedule
STARTS = ("baseline", "tuned", "random")
POPSIZE = 64  # [-] per start: a batch of 192-256 episodes, where this CPU's throughput levels off
# [-] at most: at 30, `oracle_pump` on jcb_micro digging (13.96 kJ) was above a learned policy
# (13.93 kJ, session 27); at 60 it found 13.34 kJ, still improving; at 60 `oracle_pump_valves`
# on casoli_9t digging found 82.35 kJ, at 120 79.64 kJ, still improving (session 29); four rows
# sat at 120 still improving (session 31), hence 200
GENERATIONS = 200
# [-] generations without PROGRESS, on every start, end a search: at 8 a search stops on a
# plateau it would leave (session 34: `oracle_pump` on jcb_micro levelling stopped at 17.12 kJ
# at generation 18 where a longer one went on to 14.77 kJ on a trial plant)
PATIENCE = 24
PROGRESS = 2e-3  # [-] relative fall of the best input that counts as progress


@partial(jax.jit, static_argnums=0)
def scores(core: Excavator, params: EnvParams, knots: jax.Array) -> dict[str, jax.Array]:
    """Input [J], worst-actuator RMS and max error (shares of stroke) and termination of each
    candidate schedule of ``knots`` (population, n_knots), through the env's own episode."""
    n = params.x_ref.shape[0]
    stroke = params.machine.linkage.cylinder_stroke

    def one(k):
        series = schedule_episode(core, params, schedule_table(core.action_mode, n, k))
        alive = series["alive"]
        steps = jnp.maximum(jnp.sum(alive), 1)
        err = jnp.where(alive[:, None], (series["x"] - params.x_ref) / stroke, 0.0)
        return {
            "input_J": jnp.sum(jnp.where(alive, series["ledger_step"]["input"], 0.0)),
            "rms": jnp.max(jnp.sqrt(jnp.sum(err**2, axis=0) / steps)),
            "max": jnp.max(jnp.abs(err)),
            "terminated": jnp.any(series["terminated"] & alive),
        }

    return jax.vmap(one)(knots)


def objective(score: dict[str, np.ndarray], reference_J: float) -> np.ndarray:
    """What CMA-ES minimises: input over the reference, plus :data:`PENALTY` per unit of
    relative excess over the budget and per termination."""
    excess = (np.maximum(score["rms"] / TRACKING_BUDGET.rms_share_of_stroke - 1.0, 0.0)
              + np.maximum(score["max"] / TRACKING_BUDGET.max_share_of_stroke - 1.0, 0.0)
              + score["terminated"])  # fmt: skip
    return score["input_J"] / reference_J + PENALTY * excess


def feasible(score: dict[str, np.ndarray]) -> np.ndarray:
    """Candidates inside the budget by :data:`SEARCH_MARGIN`, not terminated."""
    inside = 1.0 - SEARCH_MARGIN
    return (~score["terminated"] & (score["rms"] <= inside * TRACKING_BUDGET.rms_share_of_stroke)
            & (score["max"] <= inside * TRACKING_BUDGET.max_share_of_stroke))  # fmt: skip


def law_knots(strategy: str, machine: str, cycle: str, mode: str) -> tuple[np.ndarray, float]:
    """A law's commands as a start: its displacement trace (or constant drive speed's
    fraction) sampled at the knots, the spools the operator's; and its input energy [J]."""
    config = RunConfig(machine={"name": machine}, strategy=strategy, cycle=cycle)
    run = run_simulation(config)
    n_pump = SCHEDULE_KNOTS[mode][0]
    if STRATEGIES[strategy].circuit == "open_centre":
        drive = get_machine(machine).drive
        speed = float(tracking_inputs(config).speed)
        pump = np.full(n_pump, speed_fraction(drive, speed))
    else:
        # least squares of the trace onto the schedule's weights: its best piecewise-linear fit
        w = interpolation(len(run.series["alpha"]), n_pump)
        pump = np.linalg.lstsq(w, run.series["alpha"], rcond=None)[0]
    gains = np.full(sum(SCHEDULE_KNOTS[mode][1:]), OPERATOR_GAIN_KNOT)
    return np.clip(np.concatenate([pump, gains]), 0.0, 1.0), run.ledger["input"]


def starts_of(oracle: str) -> tuple[str, ...]:
    """The searches' starts: the baseline's schedule, the tuned constant's and a random one; an
    oracle that adds the valves also starts from the pump oracle's schedule, spools as the
    operator moves them (so it can only improve on it)."""
    return STARTS + (("oracle_pump",) if STRATEGIES[oracle].action_mode == "pump_valves" else ())


def search(oracle: str, machine: str, cycle: str, generations: int, popsize: int, seed: int,
           patience: int, pump_oracle: dict | None = None, log=print) -> dict:  # fmt: skip
    """The oracle entry of one case: the best schedule over its starts (:func:`starts_of`;
    ``pump_oracle`` is the pump oracle's entry of the same case where one is needed) and each
    start's best. Stops after ``generations``, or once no start's best has improved by
    :data:`PROGRESS` in ``patience`` generations."""
    import cma

    s = STRATEGIES[oracle]
    baseline = STRATEGIES[s.against[0]].tunes
    core = Excavator.make(machine, s.circuit, cycle, s.action_mode, CONTROL_DT, SIM_DT)
    params = core.default_params
    x_base, reference_J = law_knots(baseline, machine, cycle, s.action_mode)
    x_tuned, _ = law_knots(s.against[0], machine, cycle, s.action_mode)
    rng = np.random.default_rng(seed)
    every = np.ones(x_base.size)
    starts = {"baseline": (x_base, SIGMA_FROM_LAW, every),
              "tuned": (x_tuned, SIGMA_FROM_LAW, every),
              "random": (rng.uniform(0.0, 1.0, x_base.shape), SIGMA_RANDOM, every)}  # fmt: skip
    if "oracle_pump" in starts_of(oracle):
        if pump_oracle is None:
            raise ValueError(f"{oracle}/{machine}/{cycle}: starts from oracle_pump's schedule; "
                             "find that first")  # fmt: skip
        # the spools the operator's, as in every law's start
        x_pump = np.concatenate([pump_oracle["knots"], x_base[PUMP_KNOTS:]])
        # a converged pump schedule sits on the budget's edge: refine it, explore the gains
        stds = np.concatenate([np.full(PUMP_KNOTS, PUMP_REFINE), np.ones(x_base.size - PUMP_KNOTS)])
        starts["oracle_pump"] = (x_pump, SIGMA_FROM_LAW, stds)
    names = tuple(starts)
    options = {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9, "popsize": popsize}
    es = {name: cma.CMAEvolutionStrategy(x0, sigma, {**options, "CMA_stds": stds.tolist()})
          for name, (x0, sigma, stds) in starts.items()}  # fmt: skip
    best: dict[str, dict | None] = {name: None for name in names}
    # each start's own point first: a search never ends above where it began
    candidates = {name: [starts[name][0]] for name in names}
    evaluations, start_time = 0, time.perf_counter()
    history: dict[str, list[float]] = {name: [] for name in names}  # [J] each start's best
    for generation in range(generations + 1):
        if generation > 0:
            candidates = {name: es[name].ask() for name in names}
        flat = np.concatenate([np.asarray(candidates[n]) for n in names])
        score = jax.device_get(scores(core, params, jnp.asarray(flat, jnp.float32)))
        score = {k: np.asarray(v) for k, v in score.items()}
        evaluations += len(flat)
        values, ok, offset = objective(score, reference_J), feasible(score), 0
        for name in names:
            part = slice(offset, offset + len(candidates[name]))
            offset = part.stop
            if generation > 0:
                es[name].tell(candidates[name], values[part].tolist())
            for j in part.start + np.flatnonzero(ok[part]):
                if best[name] is None or score["input_J"][j] < best[name]["input_J"]:
                    best[name] = {"input_J": float(score["input_J"][j]),
                                  "rms_share_of_stroke": float(score["rms"][j]),
                                  "max_share_of_stroke": float(score["max"][j]),
                                  "knots": flat[j].tolist(), "generation": generation}  # fmt: skip
        for name in names:
            history[name].append(np.inf if best[name] is None else best[name]["input_J"])
        log(
            f"  generation {generation}: best within budget "
            + ", ".join(
                f"{n} {'-' if best[n] is None else round(best[n]['input_J'])} J" for n in names
            )
        )
        stalled = generation >= patience and not any(
            h[-1] < (1.0 - PROGRESS) * h[-1 - patience] for h in history.values()
        )  # every start
        if stalled:
            break
    found = [b for b in best.values() if b is not None]
    if not found:
        raise RuntimeError(f"{oracle}/{machine}/{cycle}: no schedule within the tracking budget")
    winner = min(found, key=lambda b: b["input_J"])
    inputs = [b["input_J"] for b in found]
    return {
        "knots": winner["knots"], "input_J": winner["input_J"],
        "rms_share_of_stroke": winner["rms_share_of_stroke"],
        "max_share_of_stroke": winner["max_share_of_stroke"],
        "starts": {name: (None if b is None else {k: v for k, v in b.items() if k != "knots"})
                   for name, b in best.items()},
        "spread_J": max(inputs) - min(inputs), "baseline": baseline, "baseline_input_J":
        reference_J, "generations": generation, "stopped_on": "patience" if stalled else "cap",
        "patience": patience, "evaluations": evaluations, "popsize": popsize, "seed": seed,
        "wall_s": round(time.perf_counter() - start_time, 1),
    }  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ORACLE_FILE))
    parser.add_argument("--only", nargs="*", default=None, metavar="ORACLE/MACHINE/CYCLE")
    parser.add_argument("--generations", type=int, default=GENERATIONS)
    parser.add_argument("--popsize", type=int, default=POPSIZE)
    parser.add_argument("--patience", type=int, default=PATIENCE)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    every = [f"{o}/{m}/{c}" for o in ORACLES for m in MACHINES for c in CYCLES]
    chosen = every if args.only is None else args.only
    for name in chosen:
        if name not in every:
            parser.error(f"--only: unknown {name!r}; known: {every}")
    try:
        with open(args.out) as fh:
            data = json.load(fh)
    except FileNotFoundError:
        data = {"schema": ORACLE_SCHEMA, "oracles": {}}
    fingerprint = code_fingerprint()
    if (data.get("code_fingerprint", fingerprint) != fingerprint
            or data.get("schema", ORACLE_SCHEMA) != ORACLE_SCHEMA):  # fmt: skip
        data["oracles"] = {}  # found on another plant or in another family: none of them holds
    data.update(schema=ORACLE_SCHEMA, code_fingerprint=fingerprint, control_dt=CONTROL_DT,
                sim_dt=SIM_DT, budget=TRACKING_BUDGET._asdict(), penalty=PENALTY,
                method=ORACLE_METHOD)  # fmt: skip
    for name in chosen:
        oracle, machine, cycle = name.split("/")
        pump = data["oracles"].get("oracle_pump", {}).get(machine, {}).get(cycle)
        entry = search(oracle, machine, cycle, args.generations, args.popsize, args.seed,
                       args.patience, pump)  # fmt: skip
        data["oracles"].setdefault(oracle, {}).setdefault(machine, {})[cycle] = entry
        with open(args.out, "w") as fh:
            json.dump(data, fh, indent=1)
        print(f"{name}: {entry['input_J']:.0f} J (baseline {entry['baseline_input_J']:.0f} J), "
              f"rms {100 * entry['rms_share_of_stroke']:.2f} %, spread {entry['spread_J']:.0f} J, "
              f"{entry['wall_s']} s", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
