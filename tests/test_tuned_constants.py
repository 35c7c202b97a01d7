"""The shipped tuned constants (baselines/tuned.py): made on this plant, consistent with their
own search, and loaded with named errors; the plant fingerprint that guards them."""

import json
import sys
import textwrap

import pytest

from baselines import STRATEGIES
from baselines.tuned import (
    DESIGN_CONTROL_DT,
    PID_GAIN_SCALE,
    TRACKING_BUDGET,
    TUNED_FILE,
    TUNED_SCHEMA,
    Controls,
    design_linearisations,
    load_tuned,
    within_budget,
)
from controllers import pump_margin
from controllers.pump_margin_design import margins
from excavator_env.fingerprint import code_fingerprint
from excavator_env.params import get_machine
from experiments.tune_constants import FLOOR_RTOL, TUNED

# [dB] the gain margin at the range's end: the margins are read off python-control's discrete
# frequency response, whose crossing it interpolates
GAIN_MARGIN_ATOL_DB = 0.05


@pytest.fixture(scope="module")
def shipped():
    return json.loads(TUNED_FILE.read_text())


def test_the_tuned_constants_were_made_on_this_plant(shipped):
    """Any change to the plant, its parameters, the cycles or the controllers changes the
    fingerprint: the tuned constants must then be tuned again."""
    assert shipped["fingerprint"] == code_fingerprint(), (
        f"{TUNED_FILE} was tuned on plant {shipped['fingerprint']}, this plant is "
        f"{code_fingerprint()}: run python experiments/tune_constants.py --out {TUNED_FILE}"
    )


def test_every_tuned_value_is_the_best_of_its_family_within_the_budget(shipped):
    assert shipped["budget"] == TRACKING_BUDGET._asdict()
    for strategy in TUNED:
        settings = STRATEGIES[strategy].tuned
        for machine_name, entry in shipped["strategies"][strategy].items():
            name = f"{strategy} on {machine_name}"
            assert [e["key"] for e in entry["settings"]] == [s.key for s in settings], name
            for setting, item in zip(settings, entry["settings"], strict=True):
                span = setting.range_of(machine_name)
                at = [end for end, bound in (("lower", span.lower), ("upper", span.upper))
                      if item["value"] == pytest.approx(bound, rel=FLOOR_RTOL)]  # fmt: skip
                # within the range or on an end: an end recomputed here can differ from the
                # tuning's in its last digits (the gain scale's upper end is a float64 gain
                # margin: 3e-13 of it between the tuning's host and session 26's)
                assert at or span.lower <= item["value"] <= span.upper, (name, setting.key)
                assert item["on_bound"] == (at[0] if at else None), (name, setting.key)
            assert entry["value"] == entry["settings"][0]["value"], name
            assert entry["on_floor"] == (entry["settings"][0]["on_bound"] == "lower"), name
            feasible = [r for r in entry["family"] if within_budget(r)]
            best = min(feasible, key=lambda r: r["input_J"])
            assert best["values"] == {e["key"]: e["value"] for e in entry["settings"]}, name
            # the baseline's own settings were a candidate: the tuned constant is never worse
            own_values = {e["key"]: e["baseline_value"] for e in entry["settings"]}
            (own,) = [r for r in entry["family"] if r["values"] == own_values]
            if within_budget(own):
                assert best["input_J"] <= own["input_J"], name


def test_the_pid_gain_scale_range_ends_where_the_linearised_loop_does():
    """``tuned_pump_margin_pid``'s gain scale stops at the margin loop's stability limit: there
    the designed gains' least gain margin is used up, so the loop's margin is 0 dB."""
    for machine_name in ("jcb_micro", "casoli_9t"):
        machine = get_machine(machine_name)
        params = pump_margin.default_params(machine, machine_name)
        upper = PID_GAIN_SCALE.range_of(machine_name).upper
        scaled = PID_GAIN_SCALE.apply(Controls(machine, params, 0.0), upper).pump_params
        least = min(margins(lin, scaled, DESIGN_CONTROL_DT).gain_db
                    for lin in design_linearisations(machine_name))  # fmt: skip
        assert abs(least) < GAIN_MARGIN_ATOL_DB, machine_name


def test_the_fingerprint_ignores_docstrings_and_comments_but_not_code(tmp_path, monkeypatch):
    package = tmp_path / "fingerprinted"
    package.mkdir()
    (package / "__init__.py").write_text("")
    module = package / "law.py"
    monkeypatch.syspath_prepend(str(tmp_path))

    def fingerprint(source: str) -> str:
        module.write_text(textwrap.dedent(source))
        sys.modules.pop("fingerprinted", None)
        return code_fingerprint(("fingerprinted",))

    plain = fingerprint("def gain(x):\n    return 2.0 * x\n")
    described = fingerprint('def gain(x):\n    """Twice x."""\n    # why: a comment\n'
                            "    return 2.0 * x  # [-]\n")  # fmt: skip
    changed = fingerprint("def gain(x):\n    return 2.5 * x\n")
    assert plain == described
    assert plain != changed


def test_load_tuned_names_what_is_missing_or_broken(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"tune_constants\.py"):
        load_tuned("tuned_load_sensing", "jcb_micro", tmp_path / "absent.json")
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_tuned("tuned_load_sensing", "jcb_micro", corrupt)
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"schema": "something/else"}))
    with pytest.raises(ValueError, match=TUNED_SCHEMA):
        load_tuned("tuned_load_sensing", "jcb_micro", other)
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps({"schema": TUNED_SCHEMA, "fingerprint": "0", "strategies": {}}))
    with pytest.raises(KeyError, match="'tuned_load_sensing' on 'jcb_micro'"):
        load_tuned("tuned_load_sensing", "jcb_micro", empty)
