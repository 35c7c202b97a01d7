"""What the start from the standby at the drive's nominal speed costs a constant-speed
open-centre episode (docs/learning.md, "Oracles").

    python experiments/start_speed.py [--machine casoli_9t] [--cycle jcmas_digging]

The env's episode (pump mode, the action at the speed floor all cycle) from its own standby,
settled at the nominal speed, and from a standby settled at the floor; beside them the
benchmark's rollout of ``tuned_drive_speed``, which starts from the same standby at the nominal
speed as the env (so the first and last agree). Prints the input and PAV energy [J] of each.
"""

import argparse

import equinox as eqx
import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.envs.core import Excavator, standby_state
from excavator_env.envs.episode import run_episode, stateless
from experiments.config import RunConfig
from experiments.evaluate import host_series
from experiments.simulate import run_simulation


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--machine", default="casoli_9t")
    parser.add_argument("--cycle", default="jcmas_digging")
    args = parser.parse_args(argv)
    core = Excavator.make(args.machine, "open_centre", args.cycle, "pump")
    params = core.default_params
    act, carry0 = stateless(lambda obs: -jnp.ones(1))  # the pump entry at the speed floor
    episode = jax.jit(lambda p: run_episode(core, p, jax.random.PRNGKey(0), act, carry0))
    drive = params.machine.drive
    at_floor = eqx.tree_at(lambda m: m.drive.speed_nominal, params.machine, drive.speed_min)
    settled_at_floor = eqx.tree_at(
        lambda p: p.standby, params, standby_state(core, at_floor, params.theta_guess)
    )
    rollout = run_simulation(RunConfig(machine={"name": args.machine},
                                       strategy="tuned_drive_speed", cycle=args.cycle))  # fmt: skip
    print(f"{args.machine} / {args.cycle}, the drive speed at its floor: input, PAV [J]")
    for name, p in (("env, standby at the nominal speed", params),
                    ("env, standby settled at the floor", settled_at_floor)):  # fmt: skip
        series = host_series(episode(p))
        energy = {
            k: float(np.sum(series[f"energy_{k}"], dtype=np.float64)) for k in ("input", "pav")
        }
        print(f"  {name:38s} {energy['input']:10.0f} {energy['pav']:10.0f}")
    print(f"  {'rollout, tuned_drive_speed':38s} {rollout.ledger['input']:10.0f} "
          f"{rollout.ledger['pav']:10.0f}")  # fmt: skip


if __name__ == "__main__":
    main()
