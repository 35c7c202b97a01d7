"""Configs and the CLI: bad input names the field; a simulate run writes the fixed formats."""

import csv
import json

import numpy as np
import pytest

from excavator_env.integrate import n_substeps
from experiments.cli import main
from experiments.config import load_config

CSV_INTEGRATION_RTOL = 1e-5  # float32 energies written and re-summed in float64
LEDGER_CLOSURE = 0.005  # DESIGN.md section 4: |residual| < 0.5 % of input


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (["machine.name=nope"], "machine"),
        (["circuit=nope"], "circuit"),
        (["cycle=nope"], "cycle"),
        (["bogus.key=1"], "bogus"),
        (["integrator.sim_dt=0.003"], "integrator.sim_dt"),
        (["integrator.sim_dt=-0.001"], "sim_dt"),
        (["machine.params.cylinders.dead_volume_a=[-1e-4, 1e-4, 1e-4]"], "dead_volume_a"),
        (["machine.params.pav.no_such=1"], "pav.no_such"),
        (["machine.params.pav.margin=[1, 2]"], "pav.margin"),
        (["strategy=classic_load_sensing", "circuit=open_centre"], "strategy"),
        (["machine.params.lines.work_lines_a.diameter=[0, 0.006, 0.006]"], "diameter"),
        (["controller.gain_scale=2"], "controller"),  # the fixed pump has no pump law
        (["strategy=pump_margin_pid", "controller.params.marg=1e6"], "controller.params.marg"),
        (["strategy=pump_margin_pid", "controller.params.margin=-1"], "controller.params.margin"),
        (["strategy=pump_margin_pid", "controller.gain_scale=0"], "gain_scale"),
        (["strategy=tuned_pump_margin_pid", "controller.params.margin=1e6"], "tuned constant"),
        (["strategy=tuned_pump_margin_pid", "controller.gain_scale=2"], "controller.gain_scale"),
    ],
)
def test_bad_input_names_the_field(capsys, overrides, field):
    argv = ["simulate"] + [a for o in overrides for a in ("--set", o)]
    assert main(argv) == 2
    assert field in capsys.readouterr().err


def test_substeps_checked_with_relative_tolerance():
    assert n_substeps(0.02, 0.002) == 10
    assert n_substeps(0.02, 0.02 / 7) == 7
    with pytest.raises(ValueError, match="sim_dt"):
        n_substeps(0.02, 0.0015)


def test_set_applies_a_dotted_override():
    config = load_config(None, ["cycle=jcmas_levelling"])
    assert config.cycle == "jcmas_levelling"


def test_the_controller_section_sets_the_pump_laws_fields_and_scales_its_gains():
    from experiments.simulate import build_machine, pump_controller

    designed = load_config(None, ["strategy=pump_margin_pid"])
    sets = ["strategy=pump_margin_pid", "controller.params.margin=1.2e+6",
            "controller.params.kd=1e-9", "controller.gain_scale=2"]  # fmt: skip
    changed = load_config(None, sets)
    _, base = pump_controller(designed, build_machine(designed))
    _, law = pump_controller(changed, build_machine(changed))
    assert law.margin == 1.2e6 and base.margin != law.margin
    assert law.kp == 2 * base.kp and law.ki == 2 * base.ki and law.kd == 2e-9
    assert law.derivative_time == base.derivative_time


def test_simulate_writes_the_fixed_formats(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["simulate", "--machine", "jcb_micro", "--circuit", "open_centre"]
    assert main([*argv, "--cycle", "jcmas_digging", "--out", str(out)]) == 0
    assert "residual" in capsys.readouterr().out
    record = json.loads((out / "result.json").read_text())
    assert record["schema"] == "excavator-gym/result/v1"
    assert set(record["energy_J"]) >= {"input", "pav", "valves", "residual"}
    assert (out / "config.resolved.yaml").exists()
    assert (out / "power_distribution.png").stat().st_size > 0
    with open(out / "timeseries.csv") as fh:
        rows = list(csv.DictReader(fh))
    dt = record["control_dt"]
    for key in ("input", "pav", "valves"):
        integral = sum(float(r[f"power_{key}"]) for r in rows) * dt
        np.testing.assert_allclose(integral, record["energy_J"][key], rtol=CSV_INTEGRATION_RTOL)


def test_a_strategy_picks_its_circuit_and_a_circuit_its_strategy():
    assert load_config(None, ["strategy=pump_margin_pid"]).circuit == "electro_hydraulic"
    assert load_config(None, ["circuit=load_sensing"]).strategy == "classic_load_sensing"


@pytest.mark.parametrize(
    ("machine", "cycle", "circuit", "named"),
    [
        ("jcb_micro", "bench_flow_saturation", "load_sensing", "bench_two_sections"),
        ("bench_two_sections", "jcmas_digging", "load_sensing", "bench_double_compensation"),
        ("bench_two_sections", "bench_flow_saturation", "open_centre", "load_sensing"),
    ],
)
def test_rig_and_excavator_cycles_do_not_mix(capsys, machine, cycle, circuit, named):
    argv = ["simulate", "--machine", machine, "--cycle", cycle, "--circuit", circuit]
    assert main(argv) == 2
    assert named in capsys.readouterr().err  # the error names what would be accepted


def test_open_loop_runs_report_no_tracking(tmp_path):
    for machine, cycle, circuit in (
        ("casoli_9t", "casoli_table3", "load_sensing"),
        ("bench_two_sections", "bench_double_compensation", "load_sensing"),
    ):
        out = tmp_path / cycle
        argv = ["simulate", "--machine", machine, "--circuit", circuit, "--cycle", cycle]
        assert main([*argv, "--out", str(out)]) == 0
        record = json.loads((out / "result.json").read_text())
        assert record["tracking"] is None
        with open(out / "timeseries.csv") as fh:
            header = next(csv.reader(fh))
        assert not any(name.startswith("x_ref_") for name in header)
        assert abs(record["energy_J"]["residual"]) < LEDGER_CLOSURE * record["energy_J"]["input"]
