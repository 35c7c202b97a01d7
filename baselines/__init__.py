"""Named strategies: a circuit plus the controllers that drive it (DESIGN.md section 5)."""

from dataclasses import dataclass


@dataclass(frozen=True)
class Strategy:
    """A named strategy: the circuit it runs on and how the pump is commanded."""

    name: str
    circuit: str
    description: str


STRATEGIES: dict[str, Strategy] = {
    "fixed_pump_open_centre": Strategy(
        name="fixed_pump_open_centre",
        circuit="open_centre",
        description="gear pumps at constant drive speed into the PVG 32 open-centre group; "
        "the operator moves the spools",
    ),
}
