"""Named strategies: a circuit plus the controllers that drive it (DESIGN.md section 5)."""

from dataclasses import dataclass


@dataclass(frozen=True)
class Strategy:
    """A named strategy: the circuit it runs on and how the pump is commanded."""

    name: str
    circuit: str
    description: str
    pump_law: str | None = None  # module in ``controllers`` that commands the pump, if any


STRATEGIES: dict[str, Strategy] = {
    "fixed_pump_open_centre": Strategy(
        name="fixed_pump_open_centre",
        circuit="open_centre",
        description="gear pumps at constant drive speed into the PVG 32 open-centre group; "
        "the operator moves the spools",
    ),
    "classic_load_sensing": Strategy(
        name="classic_load_sensing",
        circuit="load_sensing",
        description="hydromechanical LS pump (FC margin, PC cut-off) into the flow-sharing "
        "block; the operator moves the spools",
    ),
    "proportional_margin": Strategy(
        name="proportional_margin",
        circuit="electro_hydraulic",
        description="electro-hydraulic pump, displacement from a proportional law on the "
        "measured margin (controllers/pump_margin.py); the operator moves the spools",
        pump_law="pump_margin",
    ),
}
DEFAULT_STRATEGY = {
    "open_centre": "fixed_pump_open_centre",
    "load_sensing": "classic_load_sensing",
    "electro_hydraulic": "proportional_margin",
}
