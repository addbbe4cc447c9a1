"""What SIGINT and SIGTERM do in the workspace's command-line tools: end the
process at once with a status, raise KeyboardInterrupt, or set an event
that a loop polls.  Only stdlib modules are imported here, so that
``entry`` can install a handler before anything heavy is imported."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def exit_on_signal(status: int, line: str = "") -> None:
    """From now on SIGINT and SIGTERM end the process at once with ``status``,
    after ``line`` on standard error."""

    def handler(_signum: int, _frame: FrameType | None) -> None:
        # A file being written is not left half-written beside its name.
        outputs = sys.modules.get("chain_model_py.outputs")
        if outputs is not None:
            outputs.remove_partials()
        if line:
            os.write(2, f"{line}\n".encode())
        os._exit(status)

    for sig in SIGNALS:
        signal.signal(sig, handler)


def raise_on_signal() -> None:
    """For a command that ends on a signal itself (chain-bag play): both
    raise KeyboardInterrupt from now on."""
    for sig in SIGNALS:
        signal.signal(sig, signal.default_int_handler)


class _Held:
    """Whether an interrupt is held (:func:`held_interrupt`) and whether one came meanwhile."""

    depth = 0
    pending = False


def interrupt_on_signal(status: int, line: str) -> None:
    """For work that must be stopped cleanly (a Dask cluster's worker
    processes): the first signal says ``line`` on standard error and raises
    KeyboardInterrupt, which unwinds the work (inside :func:`held_interrupt`,
    at its end); a second ends the process at once with ``status``."""
    signalled = threading.Event()

    def handler(_signum: int, _frame: FrameType | None) -> None:
        if signalled.is_set():
            os._exit(status)
        signalled.set()
        os.write(2, f"{line}\n".encode())
        if _Held.depth:
            _Held.pending = True
            return
        raise KeyboardInterrupt

    for sig in SIGNALS:
        signal.signal(sig, handler)


@contextlib.contextmanager
def held_interrupt() -> Iterator[None]:
    """A block that :func:`interrupt_on_signal`'s interrupt does not cut
    short: one that comes during it is raised as it ends.  For starting
    what a half-start would leave broken: a Dask cluster interrupted while
    its workers start stays registered with distributed, whose exit hook
    then fails on it with a traceback."""
    _Held.depth += 1
    try:
        yield
    finally:
        _Held.depth -= 1
    if not _Held.depth and _Held.pending:
        _Held.pending = False
        raise KeyboardInterrupt


def stop_on_signal(status: int = 0) -> threading.Event:
    """For a loop that ends on a signal itself: the first signal sets the
    event; a second ends the process at once with ``status``."""
    stop = threading.Event()

    def handler(_signum: int, _frame: FrameType | None) -> None:
        if stop.is_set():
            os._exit(status)
        stop.set()

    for sig in SIGNALS:
        signal.signal(sig, handler)
    return stop
