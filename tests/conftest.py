"""Shared fixtures: simulated cycles, compiled once per cycle and step size."""

import atexit
import gc
import os
import shutil
import tempfile

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from controllers import operator
from excavator_env.circuits import open_centre
from excavator_env.cycles import get_cycle
from excavator_env.cycles.jcmas import inverse_kinematics
from excavator_env.energy import agreement_shares
from excavator_env.params import get_machine
from excavator_env.rollout import simulate_cycle

CONTROL_DT = 0.02  # [s] the default control interval
DEFAULT_SUBSTEPS = 10  # sim_dt = 2 ms, the default

# Many modules compile the same programs (a machine's cycle, an env's step); each module's
# in-memory caches are dropped below, so the suite keeps its compiled programs on disk for the
# session instead, one directory for both xdist workers (the controller makes it before they
# start and removes it at the end). Empty at the start of every run: nothing carries over
# between runs. A size limit turns on the cache's file lock, which makes it safe to share.
# The settings are also exported, so that the processes the tests start (the CLI, rl-zoo3)
# load the programs the suite has compiled rather than compiling them again; the benchmark's
# pool and Ray's workers get them from their caller (experiments.benchmark.CACHE_SETTINGS).
_XLA_CACHE_VARIABLE = "EXCAVATOR_GYM_TEST_XLA_CACHE"
_XLA_CACHE_BYTES = 8 * 2**30  # [B] a bound, never reached: it only switches the lock on
if _XLA_CACHE_VARIABLE not in os.environ:
    os.environ[_XLA_CACHE_VARIABLE] = tempfile.mkdtemp(prefix="excavator-gym-xla-")
    atexit.register(shutil.rmtree, os.environ[_XLA_CACHE_VARIABLE], ignore_errors=True)
_XLA_CACHE_SETTINGS = {
    "jax_compilation_cache_dir": os.environ[_XLA_CACHE_VARIABLE],
    "jax_compilation_cache_max_size": _XLA_CACHE_BYTES,
    "jax_persistent_cache_min_compile_time_secs": 0.5,  # [s] skip trivial programs
}
for _name, _value in _XLA_CACHE_SETTINGS.items():
    jax.config.update(_name, _value)
    os.environ[_name.upper()] = str(_value)

# Seven tenths of the suite was XLA compiling (session 24's profile). JAX's
# ``jax_disable_most_optimizations`` (XLA's backend optimisation level 0, no expensive LLVM
# passes) compiles a program about a quarter faster and runs it up to three times slower
# (session 26: the EH random episodes compile in 21.5 s instead of 27.9 s and run in 26.2 s
# instead of 7.8 s), which pays in the many modules whose programs run briefly (Flax's tests
# do the same). It changes no equation, only how XLA rounds (which fused products become
# FMAs), so a physics test holds at both levels. A module marked ``xla_optimised`` compiles at
# XLA's default level: one that replays a figure shipped from a default-level run (a replay
# is the program that made it), or one whose programs run long enough that optimising pays.
# Between modules (and so for the session fixtures) the level is the low one. It is exported
# too, so that the processes a test starts compile at its level.
_LOW_OPTIMISATION = "JAX_DISABLE_MOST_OPTIMIZATIONS"


def _set_low_optimisation(low: bool) -> None:
    jax.config.update("jax_disable_most_optimizations", low)
    os.environ[_LOW_OPTIMISATION] = "1" if low else "0"


_set_low_optimisation(True)


@pytest.fixture(autouse=True, scope="module")
def _optimisation_level(request):
    """XLA's default optimisation for a module marked ``xla_optimised``, the low one otherwise."""
    _set_low_optimisation(request.node.get_closest_marker("xla_optimised") is None)
    yield
    _set_low_optimisation(True)


# The files longest first (longest-processing-time order), each handed to whichever worker is
# free, the short ones unlisted after them: xdist keeps the collection order
# (--no-loadscope-reorder) and hands out whole files. Seconds of one worker, session 26's runs
# of this code on 2 cores, at each module's optimisation level (a file's time varies by a
# fifth between runs; the order, not the figures, matters).
_LONGEST_FIRST = (
    "tests/test_benchmark.py",  # 370, optimised
    "tests/envs/test_envs.py",  # 312
    "tests/test_training.py",  # 295
    "tests/test_reference_solve.py",  # 260, optimised
    "tests/envs/test_reward.py",  # 320 then; about 0.7 x that since session 35's two cuts
    "tests/test_excavator_circuits.py",  # 230
    "tests/test_sweeps.py",  # 165
    "tests/test_robustness.py",  # 123, optimised
    "tests/test_table3.py",  # 120
    "tests/test_imitation.py",  # 90
    "tests/envs/test_sb3.py",  # 80
    "tests/test_jax_ppo.py",  # 75
    "tests/test_continuous_rhs.py",  # 60
    "tests/test_open_centre_physics.py",  # 57
    "tests/envs/test_motions.py",  # 55
    "tests/test_load_sensing_bench.py",  # 41
    "tests/test_controllers.py",  # 39
    "tests/test_tuned_constants.py",  # 27
    "tests/test_oscillation.py",  # 26
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    def rank(item: pytest.Item) -> int:
        path = item.nodeid.split("::")[0]
        return _LONGEST_FIRST.index(path) if path in _LONGEST_FIRST else len(_LONGEST_FIRST)

    items.sort(key=rank)  # stable: each file keeps its own order


@pytest.fixture(autouse=True, scope="module")
def _free_compiled_programs():
    """Drop every compiled program after each test module. One process compiling the whole
    suite's programs aborted inside XLA's compiler (twice, at different tests, late in the
    run), as a process does that runs out of memory mappings; no module needs another's."""
    yield
    jax.clear_caches()
    gc.collect()


def assert_ledgers_agree(result: dict, reference: dict) -> None:
    """DESIGN.md section 3's convergence and reference tolerance on every category but residual."""
    for key, share in agreement_shares(result, reference).items():
        assert share < 1.0, (key, result[key], reference[key])


@pytest.fixture(scope="session")
def machine():
    return get_machine("jcb_micro")


def run_cycle(machine, name: str, n_sub: int):
    cycle = get_cycle(name, machine, CONTROL_DT)
    theta0 = jnp.asarray(inverse_kinematics(machine.linkage, cycle.waypoints[0]))
    _, ledger, series = simulate_cycle(
        open_centre, machine, operator.default_params(machine), jnp.asarray(cycle.x_ref),
        jnp.asarray(cycle.v_ref), theta0, jnp.asarray(machine.drive.speed_nominal),
        CONTROL_DT, n_sub,
    )  # fmt: skip
    arrays = {k: np.asarray(v) for k, v in series.items() if k != "ledger_step"}
    arrays["ledger_step"] = {k: np.asarray(v) for k, v in series["ledger_step"].items()}  # [J]
    return cycle, {k: float(v) for k, v in ledger.items()}, arrays


@pytest.fixture(scope="session")
def cycle_runs(machine):
    """(cycle name, substeps) -> (cycle, ledger, series) for both cycles at 2 ms and 1 ms."""
    return {
        (name, n): run_cycle(machine, name, n)
        for name in ("jcmas_digging", "jcmas_levelling")
        for n in (DEFAULT_SUBSTEPS, 2 * DEFAULT_SUBSTEPS)
    }
