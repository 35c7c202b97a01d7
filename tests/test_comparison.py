"""Issue 14's scoring of a learned row (experiments/comparison.py) on made-up records: the 5 %
target on the training cycle, not above on the held-out one, the budget, the floor, the oracle's
share and a target that lies beyond the oracle."""

from baselines.tuned import TUNED_ON
from experiments.comparison import oracle_capture, target_status

HELD_OUT = "jcmas_levelling"


def _record(input_kj: float, within: bool = True, on_floor: bool = False) -> dict:
    return {"energy_J": {"input": 1e3 * input_kj}, "within_tracking_budget": within,
            "tuned": {"on_floor": on_floor}}  # fmt: skip


def test_the_training_cycle_needs_five_percent_within_the_budget():
    tuned, oracle = _record(100.0), _record(80.0)
    assert target_status(_record(94.9), tuned, oracle, TUNED_ON) == "yes"
    assert target_status(_record(95.1), tuned, oracle, TUNED_ON) == "no"
    assert target_status(_record(90.0, within=False), tuned, oracle, TUNED_ON) == "no"
    floor = _record(100.0, on_floor=True)
    assert target_status(_record(100.05), floor, _record(100.0), TUNED_ON) == "yes"


def test_the_held_out_cycle_needs_no_more_than_the_tuned_constant():
    tuned, oracle = _record(100.0), _record(90.0)
    assert target_status(_record(99.0), tuned, oracle, HELD_OUT) == "yes"
    assert target_status(_record(101.0), tuned, oracle, HELD_OUT) == "no"


def test_a_target_the_oracle_misses_is_beyond_it_and_says_its_input():
    """A tuned constant outside the budget can spend less than any run within it: the oracle's
    best within the budget above it says the target is out of the search's reach."""
    tuned = _record(15.46, within=False)
    cell = target_status(_record(12.86, within=False), tuned, _record(17.19), HELD_OUT)
    assert cell == "beyond the oracle (17.19 kJ)"
    assert target_status(_record(97.0), _record(100.0), _record(96.0), TUNED_ON).startswith(
        "beyond"
    )  # fmt: skip
    outside = _record(17.19, within=False)  # an oracle outside the budget proves nothing
    assert target_status(_record(12.86, within=False), tuned, outside, HELD_OUT) == "no"


def test_the_captured_share_is_scored_where_the_oracle_saves_two_percent():
    tuned, oracle = _record(100.0), _record(80.0)
    assert oracle_capture(_record(86.0), tuned, oracle, TUNED_ON) == ("70.0 %", "yes")
    assert oracle_capture(_record(87.0), tuned, oracle, TUNED_ON) == ("65.0 %", "no")
    assert oracle_capture(_record(86.1), tuned, oracle, TUNED_ON) == ("69.5 %", "no")  # not "70 %"
    assert oracle_capture(_record(86.0), tuned, oracle, HELD_OUT) == ("70.0 %", "reported")
    assert oracle_capture(_record(99.0), tuned, _record(99.0), TUNED_ON) == (
        "oracle 1.0 % below", "not scored"
    )  # fmt: skip
    above = oracle_capture(_record(90.0), tuned, _record(111.0), HELD_OUT)
    assert above[0] == "oracle 11.0 % above"
