"""docs/environments.md's tables against the code and the JSON they quote: the observation
(every entry, in order, and its value against the quantity it names), actions, info keys,
episode lengths, randomisation keys, the reward's scale and the SB3 paths' cost."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from excavator_env.cycles import get_cycle
from excavator_env.envs.core import (
    CIRCUIT_MODES,
    DEFAULT_CONTROL_DT,
    JOINTS,
    OBS_SIZE,
    OBSERVATION_TABLE,
    RANDOMISATION_LIMITS,
    StepInfo,
    episode_machine,
)  # fmt: skip
from excavator_env.envs.gym_env import ACTION_NAMES, LEDGER_INFO_KEYS, ExcavatorEnv
from excavator_env.params import MACHINES, get_machine

DOCS = Path(__file__).parents[2] / "docs" / "environments.md"
# [-] of O(1) observations: float32 arithmetic of the env against float32 numpy here
OBS_ATOL = 1e-5


def _table(heading: str, first_cell: str) -> list[list[str]]:
    """The rows (cells stripped) of the first table under ``heading`` whose header row starts
    with ``first_cell``."""
    text = DOCS.read_text()
    section = text[text.index(heading) :]
    lines = section.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {first_cell} |"))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip().strip("|").split("|")])
    return rows


def test_the_observation_table_is_the_code_s():
    rows = _table("### Observations", "index")
    assert len(rows) == OBS_SIZE
    assert [tuple(r[1:]) for r in rows] == list(OBSERVATION_TABLE)
    assert [int(r[0]) for r in rows] == list(range(OBS_SIZE))


def test_each_observation_is_the_quantity_its_row_names():
    """After some steps the observation's entries equal, row by row, the quantity the table
    names under its scaling."""
    import jax

    env = ExcavatorEnv(action_mode="pump_valves")
    env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(np.array([0.5, 0.6, -0.4, 0.3], np.float32))
    params, state = env.params, env.state
    machine = episode_machine(params, state)
    out = jax.device_get(env.core.circuit.outputs(machine, state.plant))
    stroke = np.asarray(machine.linkage.cylinder_stroke)
    p_t, scale = float(machine.fluid.p_tank), float(params.pressure_scale)
    ref = np.asarray(params.x_ref)
    k = int(state.step)
    later = {"end of this step": 0, "0.1 s later": 5, "0.2 s later": 10, "0.5 s later": 25}
    for i, (quantity, _, _) in enumerate(OBSERVATION_TABLE):
        joint = next((n for n, j in enumerate(JOINTS) if quantity.startswith(f"{j} ")), None)
        if quantity.endswith(" stroke"):
            expected = 2 * out["x"][joint] / stroke[joint] - 1
        elif "rod velocity" in quantity:
            expected = out["v"][joint] / np.asarray(params.velocity_scale)[joint]
        elif "cap-side" in quantity or "rod-side" in quantity:
            side = "p_a" if "cap-side" in quantity else "p_b"
            expected = (out[side][joint] - p_t) / scale
        elif quantity in ("pump delivery pressure", "LS pressure"):
            expected = (out["p_pump" if quantity.startswith("pump") else "p_ls"] - p_t) / scale
        elif quantity == "pump displacement fraction":
            expected = out["alpha"]
        elif quantity == "drive speed":
            expected = float(state.plant.speed) / float(machine.drive.speed_nominal)
        elif "reference stroke" in quantity:
            row = min(k + later[quantity.split(", ")[1]], int(params.cycle_steps) - 1)
            expected = 2 * ref[row, joint] / stroke[joint] - 1
        elif quantity.endswith("operator spool command"):
            expected = np.asarray(state.operator_spool)[joint]
        else:
            assert quantity == "cycle phase"
            expected = k / int(params.cycle_steps)
        assert float(obs[i]) == pytest.approx(float(expected), abs=OBS_ATOL), (i, quantity)


def test_the_action_table_is_the_code_s():
    rows = {r[0].strip("`"): r for r in _table("### Actions", "mode")}
    assert set(rows) == set(ACTION_NAMES)
    for mode, names in ACTION_NAMES.items():
        entries = re.split(r"[;,] ", rows[mode][2].replace(" spool", ""))
        assert entries == list(names), mode
        circuits = [c.strip("`") for c in rows[mode][4].split(", ")]
        assert circuits == [c for c, modes in CIRCUIT_MODES.items() if mode in modes], mode


def test_the_info_table_is_what_the_single_env_gives():
    keys = [r[0].strip("`") for r in _table("### info", "key")]
    assert keys == [*StepInfo._fields, "ledger/<category>"]
    assert all(name == f"ledger/{key}" for key, name in LEDGER_INFO_KEYS.items())


def test_the_episode_lengths_are_the_cycles():
    rows = _table("### Episodes", "machine")
    assert [r[0].strip("`") for r in rows] == list(MACHINES)
    for row in rows:
        machine = get_machine(row[0].strip("`"))
        cycles = ("jcmas_digging", "jcmas_levelling")
        lengths = [get_cycle(c, machine, DEFAULT_CONTROL_DT).n_steps for c in cycles]
        assert [int(c) for c in row[1:]] == lengths, row[0]


def test_the_randomisation_table_names_the_fields_and_their_ranges():
    rows = {r[0].strip("`"): r for r in _table("**Randomisation is off", "key")}
    assert list(rows) == list(RANDOMISATION_LIMITS)
    for key in ("start_noise", "temperature_range"):
        low, high = RANDOMISATION_LIMITS[key]
        assert rows[key][3] == f"[{low:g}, {high:g}]", key


def test_the_reward_scale_table_is_the_experiment_s():
    record = json.loads((DOCS.parent / "episode_scales.json").read_text())
    rows = _table("### Reward", "machine")
    assert len(rows) == len(record["rewards"])
    for row, entry in zip(rows, record["rewards"], strict=True):
        assert row[:3] == [f"`{entry[k]}`" for k in ("machine", "circuit", "action_mode")]
        for cell, policy in zip(row[3:], ("operator", "random"), strict=True):
            assert cell == _reward_cell(entry[policy]), (row[:3], policy)


def _reward_cell(summary: dict) -> str:
    """How docs/environments.md writes one policy's episode: return, steps, percentiles."""
    p = summary["step_reward_percentiles"]
    ended = ", terminated" if summary["terminated"] else ""
    return (f"{summary['return']:,.0f} ({summary['steps']} steps{ended}); "
            f"{p['p5']:.3g} / {p['p50']:.3g} / {p['p95']:.3g}")  # fmt: skip


def test_the_sb3_cost_table_is_the_benchmark_s():
    record = json.loads((DOCS.parents[1] / "benchmarks" / "sb3_paths.json").read_text())
    rows = _table("## SB3 and rl-zoo3", "path")
    assert len(rows) == len(record["results"])
    for row, result in zip(rows, record["results"], strict=True):
        assert row[0] == f"`{result['path']}`"
        assert int(row[2].replace(",", "")) == result["batch"]
        assert row[3] == ("on" if result.get("step_infos") else "off")
        assert row[4] == f"{result['env_steps_per_s']:,.0f}"


def _leading_number(cell: str) -> tuple[float, float]:
    """The cell's first number and half a unit of its last printed digit."""
    text = re.match(r"[\d,.]+", cell).group(0).replace(",", "")
    decimals = len(text.split(".")[1]) if "." in text else 0
    return float(text), 0.5 * 10.0**-decimals


def test_the_throughput_table_quotes_the_benchmark_json():
    """Run C of the throughput table is ``benchmarks/throughput.json``, to its printed digits
    (the single env's cell in microseconds a step)."""
    record = json.loads((DOCS.parents[1] / "benchmarks" / "throughput.json").read_text())
    results = {(r["path"], r["batch"]): r for r in record["results"]}
    rows = _table("## Throughput", "path")
    assert len(rows) == len(results)
    for row in rows:
        result = results[(row[0].strip("`"), int(row[2].replace(",", "")))]
        number, half_digit = _leading_number(row[4])
        value = result.get("median_step_us", result["env_steps_per_s"])
        assert abs(number - value) <= half_digit, row
