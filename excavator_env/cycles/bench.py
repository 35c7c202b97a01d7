"""Open-loop cycles of the seed 001 test rig: spool openings and load pressures over time.

* ``bench_double_compensation`` (1500 r/min, margin 2 MPa): both sections open, section 1 held
  at 10 MPa while section 2's load rises from 5 to 15 MPa, so the highest-load role passes from
  section 1 to section 2 halfway (seed 001's double-compensation test).
* ``bench_flow_saturation`` (1000 r/min, margin 1.5 MPa): section 1 open throughout; section 2
  opens from 30 s to 70 s, taking the demand above the pump's maximum flow (seed 001's
  saturation test, where section 1's flow dropped while section 2 was open).

Loads are gauge set pressures of the rig's proportional relief valves.
"""

from dataclasses import dataclass

import numpy as np

MPA = 1.0e6  # [Pa]
RPM = 2.0 * np.pi / 60.0  # [rad/s] per r/min


@dataclass(frozen=True)
class BenchCycle:
    """Commands sampled at ``control_dt``; arrays of shape ``(n_steps, 2)``."""

    name: str
    control_dt: float  # [s]
    spool: np.ndarray  # [-] section spool commands
    load_pressure: np.ndarray  # [Pa] gauge set pressures of the load valves
    speed: float  # [rad/s] pump shaft speed
    margin: float  # [Pa] LS margin the rig's regulator is set to

    @property
    def n_steps(self) -> int:
        return int(self.spool.shape[0])

    @property
    def duration(self) -> float:
        """[s] cycle length."""
        return self.n_steps * self.control_dt


def _ramp(t: np.ndarray, t0: float, t1: float, v0: float, v1: float) -> np.ndarray:
    return v0 + (v1 - v0) * np.clip((t - t0) / (t1 - t0), 0.0, 1.0)


def _double_compensation(control_dt: float) -> BenchCycle:
    t = (np.arange(round(20.0 / control_dt)) + 1) * control_dt
    spool = np.stack([_ramp(t, 0.0, 1.0, 0.0, 0.6), _ramp(t, 0.0, 1.0, 0.0, 0.5)], axis=1)
    load = np.stack([np.full_like(t, 10.0 * MPA), _ramp(t, 5.0, 15.0, 5.0 * MPA, 15.0 * MPA)], 1)
    return BenchCycle("bench_double_compensation", control_dt, spool, load, 1500 * RPM, 2.0 * MPA)


def _flow_saturation(control_dt: float) -> BenchCycle:
    t = (np.arange(round(100.0 / control_dt)) + 1) * control_dt
    opening_2 = _ramp(t, 30.0, 31.0, 0.0, 0.9) * (1.0 - _ramp(t, 70.0, 71.0, 0.0, 1.0))
    spool = np.stack([_ramp(t, 0.0, 1.0, 0.0, 0.8), opening_2], axis=1)
    load = np.stack([np.full_like(t, 8.0 * MPA), np.full_like(t, 6.0 * MPA)], axis=1)
    return BenchCycle("bench_flow_saturation", control_dt, spool, load, 1000 * RPM, 1.5 * MPA)


BENCH_CYCLES = {
    "bench_double_compensation": _double_compensation,
    "bench_flow_saturation": _flow_saturation,
}


def get_bench_cycle(name: str, control_dt: float) -> BenchCycle:
    """The rig cycle ``name``; a clear error names the known rig cycles otherwise."""
    if name not in BENCH_CYCLES:
        raise ValueError(f"cycle: unknown rig cycle {name!r}; known: {sorted(BENCH_CYCLES)}")
    return BENCH_CYCLES[name](control_dt)
