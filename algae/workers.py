"""A stage's runs (scenario x seed units) on a pool of processes or a Ray cluster, results as
a serial run's.

Every run draws from random streams of its own (seeded by its seed, domain and scenario) and
reads nothing another run writes, so running them in separate processes changes when each
finishes, not what it computes; the results come back in the items' order. The local pool
forks the stage's process: the work may be a closure over what the stage has read (nothing is
pickled on the way in), and only each run's result crosses back. Numeric libraries stay on one
thread per process (stages/cli.py), which on these machines is faster than two threads anyway.
On Ray (`workers: ray`, the opt-in `ray` extra) the work is pickled once (Ray's cloudpickle)
and each run is a task; the sandbox limits of the stage go with it, so generated feature code
runs under the same limits on whichever machine takes the task.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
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


@dataclass(frozen=True)
class Workers:
    """Where a stage's runs go: `processes` forked processes on this machine, or, with `ray`,
    tasks of a Ray cluster (the one RAY_ADDRESS names, else a local instance Ray starts)."""

    processes: int = 1
    ray: bool = False

    def spreads(self, n_items: int) -> bool:
        """Whether n_items leave this process (else they run in it, one after another)."""
        return n_items > 1 and (self.ray or self.processes > 1)


def worker_count(value: Any, where: str) -> Workers:
    """params.yaml `workers`: 'auto' (the cores this process may use), a whole number >= 1,
    or 'ray'."""
    if value == "auto":
        return Workers(available_cores())
    if value == "ray":
        return Workers(ray=True)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise AlgaeError(
            f"{where}: field 'workers' should be 'auto', 'ray' or a whole number >= 1, "
            f"got {value!r}"
        )
    return Workers(value)


def run_units(items: Sequence[T], work: Callable[[T], R], workers: Workers) -> Iterator[R]:
    """work(item) for every item, yielded in the items' order as they are ready: in this
    process where `workers` does not spread them, else on forked processes or Ray tasks."""
    global _WORK
    if not workers.spreads(len(items)):
        yield from (work(item) for item in items)
        return
    if workers.ray:
        yield from _on_ray(items, work)
        return
    if _WORK is not None:
        raise AlgaeError("run_units: a pool is already running in this process")
    _WORK = (work, items)
    try:
        context = multiprocessing.get_context("fork")
        with context.Pool(min(workers.processes, len(items))) as pool:
            yield from pool.imap(_run_one, range(len(items)), chunksize=1)
    finally:
        _WORK = None


def _run_one(index: int) -> Any:
    assert _WORK is not None, "run_units sets the work before it forks"
    work, items = _WORK
    return work(items[index])


def _on_ray(items: Sequence[T], work: Callable[[T], R]) -> Iterator[R]:
    try:
        import ray
    except ImportError:
        raise AlgaeError(
            "params.yaml: workers 'ray' needs Ray, which is an opt-in extra: "
            "pip install -e '.[ray]' (README, Scaling)"
        ) from None
    from algae.features.values import runner_in_charge

    if not ray.is_initialized():  # RAY_ADDRESS names a cluster; without it Ray starts one here
        ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False)
    task = ray.remote(_run_with_limits)
    shared = ray.put(work)
    limits = runner_in_charge().limits
    refs = [task.remote(shared, limits, item) for item in items]
    for ref in refs:
        yield ray.get(ref)


def _run_with_limits(work: Callable[[Any], Any], limits: Any, item: Any) -> Any:
    """One Ray task: the stage's work on one run, generated code under the stage's limits."""
    from algae.features.values import CodeFeatureRunner, run_code_with

    with run_code_with(CodeFeatureRunner(limits)):
        return work(item)
