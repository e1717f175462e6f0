"""A stage's runs (scenario x seed units) on a pool of processes, results as a serial run's.

Every run draws from random streams of its own (seeded by its seed, domain and scenario) and
reads nothing another run writes, so running them in separate processes changes when each
finishes, not what it computes; the results come back in the items' order. The pool forks the
stage's process: the work may be a closure over what the stage has read (nothing is pickled
on the way in), and only each run's result crosses back. Numeric libraries stay on one thread
per process (stages/cli.py), which on these machines is faster than two threads anyway.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from algae.errors import AlgaeError

T = TypeVar("T")
R = TypeVar("R")

#: what the forked workers run: set just before the pool starts, read by `_run_one`
_WORK: tuple[Callable[[Any], Any], Sequence[Any]] | None = None


def available_cores() -> int:
    """The cores this process may run on (its affinity mask, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def worker_count(value: Any, where: str) -> int:
    """params.yaml `workers`: 'auto' (the cores this process may use) or a whole number >= 1."""
    if value == "auto":
        return available_cores()
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise AlgaeError(
            f"{where}: field 'workers' should be 'auto' or a whole number >= 1, got {value!r}"
        )
    return value


def run_units(items: Sequence[T], work: Callable[[T], R], workers: int) -> Iterator[R]:
    """work(item) for every item, yielded in the items' order as they are ready: in this
    process for one worker (or one item), else on `workers` forked processes."""
    global _WORK
    if not forks(len(items), workers):
        yield from (work(item) for item in items)
        return
    if _WORK is not None:
        raise AlgaeError("run_units: a pool is already running in this process")
    _WORK = (work, items)
    try:
        context = multiprocessing.get_context("fork")
        with context.Pool(min(workers, len(items))) as pool:
            yield from pool.imap(_run_one, range(len(items)), chunksize=1)
    finally:
        _WORK = None


def forks(n_items: int, workers: int) -> bool:
    """Whether `run_units` runs n_items on a pool (else in the calling process)."""
    return workers > 1 and n_items > 1


def _run_one(index: int) -> Any:
    assert _WORK is not None, "run_units sets the work before it forks"
    work, items = _WORK
    return work(items[index])
