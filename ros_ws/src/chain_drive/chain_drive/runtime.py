"""How this workspace's nodes start and end: rclpy started with a one-line
error, the node built with a one-line error, spun on the events executor
until SIGINT or SIGTERM, and shut down cleanly with status 0."""

from __future__ import annotations

import gc
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node


class StartupError(Exception):
    """The node cannot start: a parameter or file is invalid.  One line."""


def shutting_down(context: Context, wait_s: float = 0.2) -> bool:
    """Whether ``context`` is shut down, or is within ``wait_s``: rclpy's
    signal handler shuts contexts down from its own thread, so a callback can
    fail on an invalid context a moment before the context says so."""
    deadline = time.monotonic() + wait_s
    while context.ok():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.005)
    return True


def user_args(argv: Sequence[str]) -> list[str]:
    """The arguments before --ros-args (the program's own)."""
    args = list(argv)
    return args[1 : args.index("--ros-args")] if "--ros-args" in args else args[1:]


def run_node(name: str, factory: Callable[[], Node], argv: Sequence[str]) -> int:
    """Start rclpy and the node from ``factory``, spin it until a signal:
    0 after a clean shutdown, 2 when rclpy refuses the arguments, 1 when the
    node refuses its parameters (StartupError), each said in one line."""
    # rclpy's own handler shuts the context down on SIGINT and then calls the
    # handler it found: Python's would raise KeyboardInterrupt inside whatever
    # callback runs, which the executor logs as a fatal error of that callback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        rclpy.init(args=list(argv))
    except Exception as exc:  # rclpy raises RCLError subclasses for bad --ros-args or parameter files
        print(f"{name}: cannot start: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    try:
        node = factory()
    except StartupError as exc:
        print(f"{name}: cannot start: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    # The events executor holds a 1 kHz timer far better than the default
    # one; its spin() does not return on SIGINT/SIGTERM, spin_once() does.
    executor = EventsExecutor()
    executor.add_node(node)
    # Everything allocated so far lives as long as the node: keep it out of
    # the collector's way, so that collections stay short at 1 kHz.
    gc.collect()
    gc.freeze()
    ok = node.context.ok
    spin_once = executor.spin_once
    try:
        while ok():
            spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # A callback that failed as a signal shut the context down.
        if not shutting_down(node.context):
            raise
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def interrupt_all(processes: Sequence[subprocess.Popen[bytes]], timeout_s: float = 15.0) -> None:
    """Ctrl-C to each process in turn, as a terminal would, and wait for it;
    one that does not end within ``timeout_s`` is killed."""
    for process in processes:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
