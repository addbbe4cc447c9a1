"""Imported first by each node's program (chain_drive_node, engine_sim,
vehicle_sim), before anything heavy: from then until the node spins, SIGINT
or SIGTERM ends the program at once with one line and the status a signal
while running gives (0), instead of a KeyboardInterrupt traceback from
whatever import or parameter declaration was under way, or SIGTERM's
death with status -15.  :func:`chain_drive.runtime.run_node` calls :func:`spinning`
once rclpy's handler (which calls this one after it has shut the context
down) ends the spin loop."""

from __future__ import annotations

import os
import signal
import sys
from types import FrameType

_spinning = False


def _on_signal(signum: int, _frame: FrameType | None) -> None:
    if _spinning:
        return
    program = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "node"
    # os.write: print could meet the stream in the middle of the main thread's
    # own write and fail ("reentrant call") before the exit.
    os.write(2, f"{program}: stopped by {signal.Signals(signum).name} during start-up\n".encode())
    # At once: an exception raised here could be lost (an import's callback
    # or a C++ call of rclpy swallows it), and nothing started needs ending.
    os._exit(0)


def install() -> None:
    """SIGINT and SIGTERM to the start-up handler (again: idempotent)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _on_signal)


def spinning() -> None:
    """From now on a signal is rclpy's: it shuts the context down and the spin loop returns."""
    global _spinning  # noqa: PLW0603  (one flag for the process, as signals are)
    _spinning = True


install()
