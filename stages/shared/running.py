"""How a stage runs: its runs on the run pool with progress on stderr, the provenance its
outputs carry, its language-model use reported, and an AlgaeError turned into one line and an
exit."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import typer

from algae.artifacts import Provenance, lm_backends_of, params_hash
from algae.errors import AlgaeError
from algae.workers import Workers
from stages.shared.settings import answers_as_asked

T = TypeVar("T")
R = TypeVar("R")


def provenance(
    stage: str,
    domain: str,
    params: dict[str, Any],
    inputs: Sequence[Path | None] = (),
    backend: dict[str, Any] | None = None,
) -> Provenance:
    """The record a stage's outputs carry: its params' hash, and the language-model backends
    behind them: those its input artifacts name, plus `backend` where the stage asked one."""
    backends = set(lm_backends_of(p for p in inputs if p is not None))
    if backend is not None:
        backends.add(json.dumps(backend, sort_keys=True))
    return Provenance(stage, domain, params_hash(answers_as_asked(params)), tuple(sorted(backends)))


def asked_backend(session: Any, records: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The session's backend identity if any of the stage's LM records holds an exchange
    (cached or not); None where every query was skipped, so nothing was asked of a model."""
    return session.backend.identity if any(r["n_exchanges"] for r in records) else None


def clear_errors(command: Callable[..., None]) -> Callable[..., None]:
    """Print an AlgaeError as one line on stderr and exit 1, instead of a traceback."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        try:
            command(*args, **kwargs)
        except AlgaeError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(1) from None

    return wrapper


def report_lm_use(stage: str, session, rows: list[dict]) -> None:
    """One line on stderr: exchanges, how many reached the backend, tokens (sum of the run)."""
    exchanges = sum(r["n_exchanges"] for r in rows)
    sent = sum(r["input_tokens"] for r in rows)
    got = sum(r["output_tokens"] for r in rows)
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    outcome = ", ".join(f"{n} {status}" for status, n in sorted(statuses.items()))
    typer.echo(
        f"{stage}: {outcome}; {exchanges} language-model exchanges, {session.backend_calls} "
        f"reached the backend, {sent} tokens in, {got} out",
        err=True,
    )


def progress(items, stage: str, unit: str, total: int | None = None):
    """The items, with a progress bar on stderr (tqdm): a long stage (JACO's collect-demos and
    evaluate take about a minute) shows which unit it is at, and artifacts stay untouched. An
    iterator is shown as it yields, out of `total`."""
    from tqdm import tqdm

    if total is None:
        items = list(items)
    return tqdm(
        items, desc=stage, unit=unit, total=total, file=sys.stderr, leave=False, mininterval=1.0
    )


def each_unit(
    items: Iterable[T], work: Callable[[T], R], stage: str, unit: str, workers: Workers
) -> list[R]:
    """work(item) for every item on `workers` processes (algae.workers), the results in the
    items' order, with a progress bar."""
    from algae.workers import run_units

    items = list(items)
    return list(progress(run_units(items, work, workers), stage, unit, total=len(items)))


def each_run(
    session, items: Iterable[T], work: Callable[[T], R], stage: str, workers: Workers
) -> list[R]:
    """work(item) for every item, the results in the items' order, with a progress bar. A
    session with lm.concurrency > 1 (a network backend) has that many in flight at once on
    threads: a model's answers take seconds, and the results, the cache and the artifacts are
    those of a serial run (each exchange is keyed by its own conversation). Otherwise a local
    backend's runs (offline, replay) go to `workers` processes (each_unit), and the calls that
    reached the backend in each are added to the session's count; a network backend's stay in
    this process, one at a time (its client is not forked)."""
    from algae.lm.backends import LiveBackend

    items = list(items)
    if session.concurrency <= 1:
        local = not isinstance(session.backend, LiveBackend)
        if not (local and workers.spreads(len(items))):
            return [work(item) for item in progress(items, stage, "run")]
        _ = session.backend.identity  # resolved once, before the fork

        def counted(item: T) -> tuple[R, int]:
            before = session.backend_calls
            return work(item), session.backend_calls - before

        done = each_unit(items, counted, stage, "run", workers)
        session.backend_calls += sum(calls for _, calls in done)
        return [result for result, _ in done]
    from concurrent.futures import ThreadPoolExecutor
    from contextvars import copy_context

    _ = session.backend.identity  # the model snapshot is resolved once, before the threads
    with ThreadPoolExecutor(max_workers=session.concurrency) as pool:
        # each in the stage's context: the threads use its code-feature runner
        futures = [pool.submit(copy_context().run, work, item) for item in items]
        return [future.result() for future in progress(futures, stage, "run")]
