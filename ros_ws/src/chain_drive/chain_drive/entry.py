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
imported here; the handlers themselves are in ``signals``.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence

from .signals import SIGNALS, exit_on_signal, raise_on_signal, stop_on_signal

__all__ = ["chain_bag", "chain_topic", "exit_on_signal", "raise_on_signal", "stop_on_signal"]

INTERRUPTED = 130
"""Exit status of a file command ended by a signal, as a shell reports Ctrl-C."""
UNTIL_SIGNAL = {"record", "play"}
"""chain-bag's commands that run until a signal, which is their normal end."""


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
