"""The oracles' schedules (baselines/oracle.py) and the shipped search results (issue 14 item 4);
that no strategy beats its oracle is tested on the benchmark's rows (tests/test_benchmark.py)."""

import numpy as np
import pytest
from jax import numpy as jnp

from baselines import ORACLES, STRATEGIES
from baselines.oracle import (
    OPERATOR_GAIN_KNOT,
    ORACLE_FILE,
    SCHEDULE_KNOTS,
    SPOOL_GAIN_RANGE,
    controller,
    interpolation,
    load_oracle,
    schedule_table,
    shipped_fingerprint,
)  # fmt: skip
from excavator_env.envs.core import OBS_OPERATOR_SPOOL, OBS_SIZE, Excavator
from excavator_env.fingerprint import code_fingerprint
from excavator_env.params import MACHINES
from experiments.config import RunConfig
from experiments.oracles import CYCLES, starts_of

EXACT = 1e-6  # [-] float32 rounding of a linear interpolation of values in [0, 1]


def test_the_schedule_interpolates_its_knots_linearly():
    w = interpolation(101, 6)
    assert np.allclose(w.sum(axis=1), 1.0) and np.all(w >= 0.0)
    knots = np.array([0.0, 1.0, 0.5, 0.5, 0.2, 0.9])
    values = w @ knots
    assert values[0] == knots[0] and values[-1] == knots[-1]
    assert values[20] == pytest.approx(knots[1], abs=EXACT)  # knot 1 sits at step 20 of 100
    assert values[10] == pytest.approx(0.5 * (knots[0] + knots[1]), abs=EXACT)


def test_the_controller_maps_the_schedule_onto_the_action():
    n = 50
    core = Excavator.make("jcb_micro", "electro_hydraulic", "jcmas_digging", "pump_valves")
    knots = jnp.concatenate([jnp.full(SCHEDULE_KNOTS["pump"][0], 0.25),
                             jnp.full(sum(SCHEDULE_KNOTS["pump_valves"][1:]), 0.75)])  # fmt: skip
    act, step = controller(core, schedule_table("pump_valves", n, knots))
    obs = jnp.zeros(OBS_SIZE).at[OBS_OPERATOR_SPOOL].set(jnp.array([0.4, -0.2, 0.9]))
    action, step = act(step, obs)
    assert int(step) == 1
    # knot 0.75: a multiplier of R^(1/2) on the operator's command, clipped to the travel
    spools = np.clip(np.array([0.4, -0.2, 0.9]) * SPOOL_GAIN_RANGE**0.5, -1.0, 1.0)
    np.testing.assert_allclose(action, [-0.5, *spools], atol=EXACT)
    # the neutral knot replays the operator's own command
    knots = knots.at[SCHEDULE_KNOTS["pump"][0] :].set(OPERATOR_GAIN_KNOT)
    act, step = controller(core, schedule_table("pump_valves", n, knots))
    action, _ = act(step, obs)
    np.testing.assert_allclose(action[1:], obs[OBS_OPERATOR_SPOOL], atol=EXACT)


@pytest.mark.parametrize("oracle", ORACLES)
def test_each_shipped_oracle_is_found_on_this_plant_from_three_starts(oracle):
    assert shipped_fingerprint() == code_fingerprint(), (
        f"{ORACLE_FILE} was found on plant code {shipped_fingerprint()}, the plant is "
        f"{code_fingerprint()}: run python experiments/retrain_shipped.py"
    )
    mode = STRATEGIES[oracle].action_mode
    for machine in MACHINES:
        for cycle in CYCLES:
            entry = load_oracle(oracle, machine, cycle)
            assert len(entry["knots"]) == sum(SCHEDULE_KNOTS[mode])
            assert set(entry["starts"]) == set(starts_of(oracle))
            found = [s["input_J"] for s in entry["starts"].values() if s is not None]
            assert entry["input_J"] == min(found)
            assert entry["spread_J"] == pytest.approx(max(found) - min(found))


@pytest.mark.parametrize(
    ("section", "named"),
    [({"integrator": {"sim_dt": 0.001}}, "integrator.sim_dt"),
     ({"operator": {"gain": 5.0}}, "operator.gain")],
)  # fmt: skip
def test_a_replay_under_other_conditions_than_the_search_is_refused(section, named):
    from experiments.evaluate import run_in_env

    config = RunConfig(machine={"name": "jcb_micro"}, strategy="oracle_pump",
                       cycle="jcmas_digging", **section)  # fmt: skip
    with pytest.raises(ValueError, match=named):
        run_in_env([config])


def test_an_oracle_missing_from_the_shipped_file_is_named():
    with pytest.raises(ValueError, match="no oracle oracle_pump/jcb_micro/casoli_table3"):
        load_oracle("oracle_pump", "jcb_micro", "casoli_table3")


def _shipped_with(monkeypatch, change):
    import copy

    import baselines.oracle as module

    data = copy.deepcopy(module._shipped())
    change(data)
    monkeypatch.setattr(module, "_shipped", lambda: data)


def test_a_schedule_of_the_wrong_length_is_named(monkeypatch):
    def truncate(data):
        data["oracles"]["oracle_pump"]["jcb_micro"]["jcmas_digging"]["knots"] = [0.5] * 3

    _shipped_with(monkeypatch, truncate)
    with pytest.raises(ValueError, match="knots: 3 values, the schedule takes 24"):
        load_oracle("oracle_pump", "jcb_micro", "jcmas_digging")


def test_an_oracle_found_on_another_plant_is_not_replayed(monkeypatch):
    from baselines.oracle import check_conditions

    _shipped_with(monkeypatch, lambda data: data.update(code_fingerprint="0" * 16))
    with pytest.raises(ValueError, match="code_fingerprint: found on plant code '0000"):
        check_conditions(0.02, 0.002, {})


def test_an_oracle_file_of_another_family_is_refused(monkeypatch, tmp_path):
    import json

    import baselines.oracle as module

    old = tmp_path / "oracles.json"  # v1 stored spool gains 1 + u, which v2 would misread
    old.write_text(json.dumps({"schema": "excavator-gym/oracles/v1", "oracles": {}}))
    monkeypatch.setattr(module, "ORACLE_FILE", old)
    with pytest.raises(ValueError, match="schema 'excavator-gym/oracles/v1', not"):
        module._shipped.__wrapped__()
