"""The local backend: each group of trials one vmapped program, the groups across a process pool.

Groups (:func:`experiments.sweeps.trials.group_key`) go to ``workers`` spawned processes, as the
benchmark's programs do (compiling is most of a short trial's time); with one worker they run in
this process. Outcomes are recorded as each group finishes, so a sweep killed midway keeps the
groups it finished. A group with any unfinished trial runs again whole: its batch's
composition sets the float32 rounding, so a resumed sweep gives the numbers an uninterrupted one
does.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

import jax
from tqdm import tqdm

from experiments.sweeps.config import Trial
from experiments.sweeps.trials import run_group

OnDone = Callable[[Trial, dict[str, Any], str], None]
BACKEND = "local"


def _worker_init(cache: dict) -> None:
    from experiments.benchmark import _worker_init as benchmark_worker_init

    benchmark_worker_init(cache)


def run_local(
    kind: str,
    groups: list[list[Trial]],
    out_dir: str,
    metrics: list[str],
    workers: int,
    progress: bool,
    on_done: OnDone,
) -> None:
    """Run ``groups``; ``on_done(trial, outcome, backend)`` as each group finishes."""
    from experiments.benchmark import CACHE_SETTINGS

    bar = tqdm(total=sum(map(len, groups)), desc="sweep", unit="trial", disable=not progress)
    if workers <= 1 or len(groups) <= 1:
        for group in groups:
            for trial, outcome in zip(group, run_group(kind, group, out_dir, metrics), strict=True):
                on_done(trial, outcome, BACKEND)
            bar.update(len(group))
    else:
        context = multiprocessing.get_context("spawn")  # a fresh JAX per worker, never forked
        cache = {k: jax.config.values[k] for k in CACHE_SETTINGS}
        with ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                 initializer=_worker_init, initargs=(cache,)) as pool:  # fmt: skip
            futures = {pool.submit(run_group, kind, g, out_dir, metrics): g for g in groups}
            for future in as_completed(futures):
                group = futures[future]
                for trial, outcome in zip(group, future.result(), strict=True):
                    on_done(trial, outcome, BACKEND)
                bar.update(len(group))
    bar.close()
