"""What an RL user should expect of an episode (docs/environments.md, issue 16 item 6): its
length per machine x cycle, and the reward's scale per circuit x action mode on digging.

    python experiments/episode_scales.py --out docs/episode_scales.json

Two policies, each one full episode from the cycle's start, randomisation off:

* ``operator``: the spools at the operator's suggestion (observed), the pump entry at the
  fixed-pump baseline's drive speed (open centre, the nominal speed) or at full displacement
  (electro-hydraulic): a policy that completes the cycle at the designed tracking;
* ``random``: uniform random actions (key 0), what an untrained agent meets; it ends when the
  front leaves the cycle (the terminal penalty is then most of its return).

Per policy: the return, the steps taken, and the per-step reward's 5th, 50th and 95th
percentiles over the steps before the last (the terminal step's penalty left out).
"""

import argparse
import json

import jax
import numpy as np
from jax import numpy as jnp

from excavator_env.cycles import CYCLE_KINDS
from excavator_env.envs.core import (
    CIRCUIT_MODES,
    OBS_OPERATOR_SPOOL,
    Excavator,
    default_params,
    speed_fraction,
)  # fmt: skip
from excavator_env.envs.episode import run_episode, stateless
from excavator_env.params import MACHINES

CYCLE = "jcmas_digging"
PERCENTILES = (5, 50, 95)


def _operator(core: Excavator, params):
    """The operator's spools and the baseline's pump entry, as an env controller."""
    drive = params.machine.drive
    if core.circuit_name == "open_centre":
        pump = 2.0 * speed_fraction(drive, drive.speed_nominal) - 1.0
    else:
        pump = 1.0  # full displacement

    def policy(obs):
        spool = obs[OBS_OPERATOR_SPOOL]
        if core.action_mode == "valves":
            return spool
        if core.action_mode == "pump":
            return jnp.reshape(pump, (1,))
        return jnp.concatenate([jnp.reshape(pump, (1,)), spool])

    return stateless(policy)


def _random(core: Excavator):
    def act(key, obs):
        key, sample = jax.random.split(key)
        return jax.random.uniform(sample, (core.action_size,), minval=-1.0, maxval=1.0), key

    return act, jax.random.PRNGKey(0)


def summary(series: dict) -> dict:
    alive = np.asarray(series["alive"])
    rewards = np.asarray(series["reward"])[alive]
    steps = int(alive.sum())
    return {
        "return": float(series["return"]),
        "steps": steps,
        "terminated": bool(np.asarray(series["terminated"])[alive].any()),
        "step_reward_percentiles": dict(
            zip(
                [f"p{q}" for q in PERCENTILES],
                np.percentile(rewards[:-1], PERCENTILES).round(4).tolist(),
                strict=True,
            )
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/episode_scales.json")
    args = parser.parse_args()
    cycles = sorted(c for c, kind in CYCLE_KINDS.items() if kind == "tracking")
    lengths = {
        m: {c: int(default_params(Excavator.make(m, cycle=c)).cycle_steps) for c in cycles}
        for m in MACHINES
    }
    rewards = []
    for machine in MACHINES:
        for circuit, modes in CIRCUIT_MODES.items():
            for mode in modes:
                core = Excavator.make(machine, circuit, CYCLE, mode)
                params = default_params(core)
                row = {"machine": machine, "circuit": circuit, "action_mode": mode}
                for name, (act, carry0) in (("operator", _operator(core, params)),
                                            ("random", _random(core))):  # fmt: skip
                    episode = jax.jit(lambda p, a=act, c=carry0, k=core: run_episode(
                        k, p, jax.random.PRNGKey(0), a, c))  # fmt: skip
                    row[name] = summary(jax.device_get(episode(params)))
                rewards.append(row)
                print(machine, circuit, mode, {k: row[k]["return"] for k in ("operator", "random")})
    record = {"schema": "excavator-gym/episode-scales/v1", "cycle": CYCLE,
              "episode_steps": lengths, "rewards": rewards}  # fmt: skip
    with open(args.out, "w") as fh:
        json.dump(record, fh, indent=2)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
