"""Cycle design constraints on every machine: strokes in range, flow demand within the smallest
supply and each section's capacity (DESIGN.md 5)."""

import numpy as np
import pytest

from excavator_env.cycles import CYCLE_KINDS, get_cycle
from excavator_env.params import MACHINES, get_machine
from excavator_env.plant.pump import gear_pump

SUPPLY_FRACTION = 0.8  # DESIGN.md section 5: at most 80 % of the smallest supply flow
TRACKING_CYCLES = [name for name, kind in CYCLE_KINDS.items() if kind == "tracking"]


def smallest_supply(machine) -> float:
    """[m^3/s] the least flow any circuit's pump delivers at the nominal speed: the fixed pump at
    its lowest relief setting, the swash-plate pump at full stroke at its cut-off."""
    speed, fl = machine.drive.speed_nominal, machine.fluid
    p_relief = float(np.min(np.asarray(machine.relief.p_crack)))
    p_cutoff = fl.p_tank + machine.ls.regulator.cutoff
    return min(
        float(gear_pump(machine.pump, fl, speed, p_relief).flow),
        float(gear_pump(machine.ls.pump.hydraulics, fl, speed, p_cutoff).flow),
    )


@pytest.mark.parametrize("machine_name", MACHINES)
@pytest.mark.parametrize("name", TRACKING_CYCLES)
def test_strokes_in_range_and_flow_within_supply(machine_name, name):
    machine = get_machine(machine_name)
    cycle = get_cycle(name, machine, 0.02)
    stroke = np.asarray(machine.linkage.cylinder_stroke)
    assert np.all(cycle.x_ref >= 0.0) and np.all(cycle.x_ref <= stroke)
    cyl = machine.cylinders
    demand = np.where(
        cycle.v_ref > 0, np.asarray(cyl.area_a) * cycle.v_ref, -np.asarray(cyl.area_b) * cycle.v_ref
    )
    assert demand.sum(axis=1).max() <= SUPPLY_FRACTION * smallest_supply(machine)
    # each section at most what the smallest spool passes fully open at the PAV margin, and at
    # the flow-sharing block's metering drop (margin less the compensator spring)
    kv = float(np.min(np.asarray(machine.spools.kv_pa)))
    assert demand.max() <= kv * np.sqrt(float(machine.pav.margin))
    block, margin = machine.ls.sections, machine.ls.regulator.margin
    drop = margin - np.asarray(block.preload) - np.asarray(block.gradient)
    assert demand.max() <= float(np.min(np.asarray(block.kv_meter) * np.sqrt(drop)))


@pytest.mark.parametrize("name", TRACKING_CYCLES)
def test_cycles_scale_with_the_machine(name):
    """A larger machine's cycle is the micro one with every length times its scale."""
    micro, big = get_machine("jcb_micro"), get_machine("casoli_9t")
    scale = big.duty.length_scale / micro.duty.length_scale
    small_wp = get_cycle(name, micro, 0.02).waypoints
    big_wp = get_cycle(name, big, 0.02).waypoints
    for a, b in zip(small_wp, big_wp, strict=True):
        assert b.x == pytest.approx(scale * a.x)
        assert b.y - big.linkage.ground_y == pytest.approx(scale * (a.y - micro.linkage.ground_y))
        assert b.bucket_angle == a.bucket_angle
