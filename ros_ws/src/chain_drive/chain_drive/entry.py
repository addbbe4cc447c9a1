"""The first code of ``chain-bag`` and ``chain-topic``: Ctrl-C and SIGTERM
are caught before anything heavy is imported, so that a signal at any moment
ends the program without a traceback, with at most one line and the same
status.

Until a command takes the signals over, a signal ends the process at once
(nothing it must finish has started): status 0 for the commands that run
until a signal (``chain-bag record`` and ``play``, ``chain-topic``), as the
nodes end; 130 and the line ``interrupted`` for chain-bag's file commands
(``compare``, ``replay``, ...), so that a script never takes an interrupted
comparison for a pass.  An exception raised from a signal handler could be
swallowed by C code that calls back into Python (a message being decoded),
so a file command is never interrupted that way.  Only stdlib modules are
imported here.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from types import FrameType

INTERRUPTED = 130
"""Exit status of a file command ended by a signal, as a shell reports Ctrl-C."""
UNTIL_SIGNAL = {"record", "play"}
"""chain-bag's commands that run until a signal, which is their normal end."""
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


def _main(load: Callable[[], Callable[[Sequence[str] | None], int]], interrupted: int) -> int:
    """The command's status, or ``interrupted`` if a KeyboardInterrupt
    (raise_on_signal) got out of it."""
    try:
        code = load()(None)
    except KeyboardInterrupt:
        code = interrupted
    # Whatever comes while the interpreter ends must not change the status.
    for sig in SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    return code


def chain_bag() -> int:
    command = next((a for a in sys.argv[1:] if not a.startswith("-")), "")
    status = 0 if command in UNTIL_SIGNAL else INTERRUPTED
    exit_on_signal(status, "" if status == 0 else "chain-bag: interrupted")

    def load() -> Callable[[Sequence[str] | None], int]:
        from .bag_cli import main

        return main

    return _main(load, status)


def chain_topic() -> int:
    exit_on_signal(0)

    def load() -> Callable[[Sequence[str] | None], int]:
        from .topic_cli import main

        return main

    return _main(load, 0)
