"""Duty cycles: reference cylinder strokes sampled at the control rate."""

from excavator_env.cycles.jcmas import CYCLES, Cycle, Waypoint, get_cycle

__all__ = ["CYCLES", "Cycle", "Waypoint", "get_cycle"]
