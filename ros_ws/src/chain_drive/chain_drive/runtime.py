"""How this workspace's nodes start and end: the parameter files checked
with a one-line error, rclpy started with a one-line error, the node built
with a one-line error (and a warning for a parameter file that has no entry
for it), spun on the events executor until SIGINT or SIGTERM, and shut down
cleanly with status 0, whenever the signal comes (quiet_start)."""

from __future__ import annotations

import gc
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence

import rclpy
from chain_model_py.paramfile import ParameterFileError, load_yaml, unmatched_file_warning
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


def params_files(argv: Sequence[str]) -> list[str]:
    """The files given with --params-file, in order."""
    return [argv[i + 1] for i, arg in enumerate(argv[:-1]) if arg == "--params-file"]


def _check_files(name: str, files: Sequence[str]) -> bool:
    """Whether every parameter file reads; if not, the one-line reason is
    said.  rcl's own parse error is a paragraph, and rcl reads a file with
    no bound on its size or nesting: this says what is wrong first."""
    try:
        for path in files:
            load_yaml(path)
    except ParameterFileError as exc:
        print(f"{name}: cannot start: {exc}", file=sys.stderr)
        return False
    return True


def _start_rclpy(name: str, argv: Sequence[str]) -> bool:
    """Whether rclpy took the arguments; if not, the first line of its
    error is said."""
    try:
        rclpy.init(args=list(argv))
    except Exception as exc:  # rclpy raises RCLError subclasses for bad --ros-args or parameter files
        print(f"{name}: cannot start: {str(exc).splitlines()[0]}", file=sys.stderr)
        return False
    return True


def _construct(name: str, factory: Callable[[], Node], files: Sequence[str]) -> Node | int:
    """The node from ``factory``, with a warning for each parameter file that
    has no entry for it; or the exit status when it cannot be built: 1 for
    a StartupError, 0 for a signal during construction."""
    try:
        node = factory()
        for path in files:
            warning = unmatched_file_warning(path, node.get_name(), node.get_namespace())
            if warning is not None:
                node.get_logger().warning(warning)
    except StartupError as exc:
        print(f"{name}: cannot start: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    except Exception:
        if rclpy.ok():
            raise
        # A signal's rclpy handler shut the context down under the node's
        # construction, and quiet_start's handler, which ends the program
        # with its line, has not run yet: the same end.
        print(f"{name}: stopped during start-up", file=sys.stderr)
        return 0
    return node


def _spin(node: Node) -> None:
    """Spin ``node`` until its context is shut down, then destroy it and
    shut rclpy down."""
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


def run_node(name: str, factory: Callable[[], Node], argv: Sequence[str]) -> int:
    """Start rclpy and the node from ``factory``, spin it until a signal:
    0 after a clean shutdown or a signal during start-up, 2 when a parameter
    file or rclpy refuses the arguments, 1 when the node refuses its
    parameters (StartupError), each said in one line."""
    # Here, not at the top: the demos import this module for interrupt_all,
    # and their own Ctrl-C must stop what they started.
    from . import quiet_start

    quiet_start.install()
    files = params_files(argv)
    if not _check_files(name, files) or not _start_rclpy(name, argv):
        return 2
    node = _construct(name, factory, files)
    if isinstance(node, int):
        return node
    # A signal from here on shuts the context down (rclpy's handler): the loop below does not run or ends.
    quiet_start.spinning()
    _spin(node)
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
