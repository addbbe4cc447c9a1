"""Many independent cases (rides, bags) on a Dask cluster, or in this
process: the one engine behind ``motorcycle-sweep`` and the folder forms of
``chain-bag replay`` and ``chain-bag duty``.

A case is a picklable value and the work a module-level function of it,
importable on every worker (the workspace installed there too). A case that
fails raises inside its function, which the engine turns into that case's
error; a worker that dies takes its cases to another worker (Dask reruns
them), and a case that kills workers over and over is reported as lost.
Outcomes come back in the cases' order, whatever the number of workers.
"""

from __future__ import annotations

import asyncio
import contextlib
import importlib
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from .signals import held_interrupt

C = TypeVar("C")
R = TypeVar("R")

DEFAULT_SCHEDULER = "local"
"""A ``distributed.LocalCluster`` of this machine's cores."""


def scheduler_arg(text: str) -> str | None:
    """An argparse type: a scheduler's address, ``local``, or ``serial``
    (None: this process, no Dask)."""
    return None if text == "serial" else text


@dataclass(frozen=True)
class Outcome(Generic[C, R]):
    """A case and its result, or why it has none."""

    case: C
    result: R | None
    error: str = ""


class BatchError(Exception):
    """The cluster cannot be reached or started."""


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def attempt(work: Callable[[C], R], case: C) -> Outcome[C, R]:
    """``work(case)``, its exception the case's error (a worker runs this)."""
    try:
        return Outcome(case, work(case))
    except Exception as exc:  # any failure is the case's, reported with it
        return Outcome(case, None, _one_line(exc))


class Progress:
    """A line on standard error every ``every_s`` seconds of a long run,
    and at its end: cases done of the total, failures, the rate."""

    def __init__(self, total: int, label: str, every_s: float = 2.0) -> None:
        self.total, self.label, self.every_s = total, label, every_s
        self.done = self.failed = 0
        self.start = self.shown = time.monotonic()

    def __call__(self, outcome: Outcome[Any, Any]) -> None:
        self.done += 1
        self.failed += bool(outcome.error)
        now = time.monotonic()
        if self.done == self.total or now - self.shown >= self.every_s:
            self.shown = now
            rate = self.done / max(now - self.start, 1e-9)
            failed = f", {self.failed} failed" if self.failed else ""
            print(
                f"{self.label}: {self.done}/{self.total} cases{failed}, {rate:.2f} cases/s", file=sys.stderr, flush=True
            )


def _distributed(name: str) -> Any:
    """A name from distributed, imported only when a cluster is used (BatchError without it)."""
    try:
        module = importlib.import_module("distributed")
    except ImportError:
        raise BatchError(
            "Dask is not installed (pip install dask distributed, see README); --scheduler serial runs in this process"
        ) from None
    return getattr(module, name)


@contextlib.contextmanager
def _whole(make: Callable[[], Any]) -> Iterator[Any]:
    """``make()``'s cluster or client, made whole before a signal's
    interrupt is let through (``signals.held_interrupt``), closed on leaving."""
    made = None
    try:
        with held_interrupt():
            made = make()
    except KeyboardInterrupt:
        if made is not None:
            made.close()
        raise
    with made:
        yield made


@contextlib.contextmanager
def _client(scheduler: str, workers: int | None) -> Iterator[Any]:
    """A Dask client of ``scheduler`` (an address, or ``local`` for a
    LocalCluster of ``workers`` single-threaded processes)."""
    # distributed's own logging would print each worker's start and stop, and
    # a stopping cluster's lost heartbeats as tracebacks: what fails is the
    # cases' (their outcomes) or this module's (BatchError), said in one line.
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    Client, LocalCluster = _distributed("Client"), _distributed("LocalCluster")

    if scheduler == DEFAULT_SCHEDULER:
        n = workers or len(os.sched_getaffinity(0))

        def local_cluster() -> Any:
            try:
                return LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.CRITICAL,
                )
            except Exception as exc:  # ports, resources: any reason the cluster cannot start
                raise BatchError(f"cannot start a local Dask cluster: {_one_line(exc)}") from None

        with _whole(local_cluster) as cluster, _whole(lambda: Client(cluster)) as client:
            yield client
        return
    try:
        client = Client(scheduler, timeout="10s")
    except Exception as exc:  # OSError, TimeoutError, ValueError for a bad address
        raise BatchError(f"cannot reach the Dask scheduler at {scheduler}: {_one_line(exc)}") from None
    with client:
        yield client


def run_cases(
    work: Callable[[C], R],
    cases: Sequence[C],
    scheduler: str | None = DEFAULT_SCHEDULER,
    workers: int | None = None,
    progress: Callable[[Outcome[C, R]], None] | None = None,
) -> list[Outcome[C, R]]:
    """Every case's outcome, in the cases' order: on the Dask scheduler at
    ``scheduler`` (``local``: a LocalCluster of ``workers`` processes), or
    in this process for None."""
    if scheduler is None:
        outcomes = []
        for case in cases:
            outcomes.append(attempt(work, case))
            if progress is not None:
                progress(outcomes[-1])
        return outcomes
    as_completed = _distributed("as_completed")
    with _client(scheduler, workers) as client:
        # pure=False: two equal cases are still two cases.
        futures = client.map(attempt, [work] * len(cases), list(cases), pure=False)
        slot = {f.key: i for i, f in enumerate(futures)}
        results: list[Outcome[C, R] | None] = [None] * len(cases)
        for future in as_completed(futures):
            i = slot[future.key]
            try:
                results[i] = future.result()
            except (Exception, asyncio.CancelledError) as exc:  # KilledWorker, or cancelled by the scheduler
                results[i] = Outcome(cases[i], None, f"lost: {_one_line(exc)}")
            if progress is not None:
                progress(results[i])  # type: ignore[arg-type]
    return [r for r in results if r is not None]
