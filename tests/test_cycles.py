"""Cycle design constraints: strokes in range, flow demand within the supply (DESIGN.md 5)."""

import numpy as np
import pytest

from excavator_env.cycles import CYCLES, get_cycle
from excavator_env.plant.pump import gear_pump

SUPPLY_FRACTION = 0.8  # DESIGN.md section 5: at most 80 % of the smallest supply flow


@pytest.mark.parametrize("name", CYCLES)
def test_strokes_in_range_and_flow_within_supply(machine, name):
    cycle = get_cycle(name, machine, 0.02)
    stroke = np.asarray(machine.linkage.cylinder_stroke)
    assert np.all(cycle.x_ref >= 0.0) and np.all(cycle.x_ref <= stroke)
    cyl = machine.cylinders
    demand = np.where(
        cycle.v_ref > 0, np.asarray(cyl.area_a) * cycle.v_ref, -np.asarray(cyl.area_b) * cycle.v_ref
    )
    # the pump's delivered flow at the relief setting: the least it ever supplies
    p_max = float(np.asarray(machine.relief.p_crack)[0])
    supply = float(gear_pump(machine.pump, machine.fluid, machine.drive.speed_nominal, p_max).flow)
    assert demand.sum(axis=1).max() <= SUPPLY_FRACTION * supply
    # each section at most what the smallest spool passes fully open at the PAV margin
    kv = float(np.min(np.asarray(machine.spools.kv_pa)))
    assert demand.max() <= kv * np.sqrt(float(machine.pav.margin))
