"""Real ROS 2 for the tests: the node as a separate process, started the way
`ros2 run` starts it, and a probe node in this process on the same private
DDS domain, with real publishers, subscribers and parameter services."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Generic, TypeVar

import rclpy
from ament_index_python.packages import get_package_prefix
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from domain_coordinator import domain_id
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters, SetParametersAtomically
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

M = TypeVar("M")


def executable(package: str, name: str) -> str:
    """lib/<package>/<name> under the package's prefix in the ament index,
    which is where `ros2 run` looks."""
    path = Path(get_package_prefix(package)) / "lib" / package / name
    assert path.is_file(), f"{path} is not installed: run `make test`"
    return str(path)


SIGTERM_BIT = 1 << (signal.SIGTERM - 1)


def catches_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a SIGTERM handler (SigCgt in
    /proc/PID/status): true once a program's own first line has run, since
    Python itself never catches SIGTERM."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) & SIGTERM_BIT)


def wait_until_it_catches_sigterm(popen: subprocess.Popen[Any], timeout_s: float = 30.0) -> None:
    """Until the program behind ``popen`` has run its first line (or ended)."""
    deadline = time.monotonic() + timeout_s
    while not catches_sigterm(popen.pid) and popen.poll() is None:
        assert time.monotonic() < deadline, "the program never caught SIGTERM"
        time.sleep(0.001)


def ros_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Process:
    """A child process with its output in a file; always ended and waited for."""

    def __init__(self, args: list[str], domain: int, log: Path) -> None:
        self.log_path = log
        self._log = open(log, "w")  # noqa: SIM115 - closed in stop()
        self.popen = subprocess.Popen(args, env=ros_env(domain), stdout=self._log, stderr=subprocess.STDOUT)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self._log.close()
        return self.popen.returncode

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def alive(self) -> bool:
        return self.popen.poll() is None


def chain_bag_process(domain: int, log: Path, *args: str) -> Process:
    """``ros2 run chain_drive chain-bag ARGS`` as a child process on ``domain``."""
    return Process([executable("chain_drive", "chain-bag"), *args], domain, log)


class Inbox(Generic[M]):
    """Messages received on one topic, safe to read from the test thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._messages: list[M] = []

    def put(self, msg: M) -> None:
        with self._lock:
            self._messages.append(msg)

    @property
    def messages(self) -> list[M]:
        with self._lock:
            return list(self._messages)

    def count(self) -> int:
        with self._lock:
            return len(self._messages)

    def last(self) -> M | None:
        with self._lock:
            return self._messages[-1] if self._messages else None

    def clear(self) -> None:
        with self._lock:
            self._messages.clear()


class Probe:
    """A node in the test process on the node's domain, spun in a thread."""

    def __init__(self, domain: int, target: str = "/chain_drive") -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("test_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.target = target
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:
                if self.context.ok():
                    raise

    def close(self) -> None:
        self.context.try_shutdown()
        self._thread.join(timeout=5)
        self.node.destroy_node()

    def publisher(self, msg_type: type, topic: str, qos: QoSProfile | int = 10) -> Any:
        return self.node.create_publisher(msg_type, topic, qos)

    def inbox(self, msg_type: type[M], topic: str, qos: QoSProfile | int = 10) -> Inbox[M]:
        box: Inbox[M] = Inbox()
        self.node.create_subscription(msg_type, topic, box.put, qos)
        return box

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 10.0) -> Any:
        """One request, sent again every 2 s until answered: a service is
        ready once its request reader is matched, and a request sent before
        the server's reply writer has matched this client's reader gets an
        answer nobody receives (a start-up race of DDS discovery)."""
        client = self.node.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f"no service {name}"
            deadline = time.monotonic() + timeout
            while True:
                future = client.call_async(request)
                resend = min(deadline, time.monotonic() + 2.0)
                while not future.done() and time.monotonic() < resend:
                    time.sleep(0.01)
                if future.done():
                    return future.result()
                client.remove_pending_request(future)
                assert time.monotonic() < deadline, f"{name} did not answer"
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, **values: Any) -> list[SetParametersResult]:
        """One SetParameters request, as `ros2 param set` sends."""
        request = SetParameters.Request(parameters=[_msg(k, v) for k, v in values.items()])
        return list(self.call(SetParameters, f"{self.target}/set_parameters", request).results)

    def set_parameters_atomically(self, **values: Any) -> SetParametersResult:
        request = SetParametersAtomically.Request(parameters=[_msg(k, v) for k, v in values.items()])
        return self.call(SetParametersAtomically, f"{self.target}/set_parameters_atomically", request).result

    def get_parameters(self, *names: str) -> list[Any]:
        response = self.call(GetParameters, f"{self.target}/get_parameters", GetParameters.Request(names=list(names)))
        return [
            Parameter.from_parameter_msg(ParameterMsg(name=n, value=v)).value
            for n, v in zip(names, response.values, strict=True)
        ]

    def describe(self, *names: str) -> list[ParameterDescriptor]:
        request = DescribeParameters.Request(names=list(names))
        return list(self.call(DescribeParameters, f"{self.target}/describe_parameters", request).descriptors)


def _msg(name: str, value: Any) -> ParameterMsg:
    return Parameter(name, value=value).to_parameter_msg()


def wait_for(predicate: Callable[[], Any], timeout: float = 10.0, what: str = "condition") -> Any:
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.02)


def next_status(
    diagnostics: Inbox[DiagnosticArray],
    name: str,
    predicate: Callable[[DiagnosticStatus], bool],
    timeout: float,
) -> DiagnosticStatus:
    """The first status called ``name`` that matches ``predicate``, from the
    last report received on: every report is looked at, so that a status that
    holds for one report is found however late the test reads."""
    seen = max(0, diagnostics.count() - 1)

    def find() -> DiagnosticStatus | None:
        nonlocal seen
        arrived = diagnostics.messages[seen:]
        seen += len(arrived)
        for msg in arrived:
            mine = [s for s in msg.status if s.name == name]
            if mine and predicate(mine[0]):
                return mine[0]
        return None

    status: DiagnosticStatus = wait_for(find, timeout, f"a matching {name!r} diagnostics status")
    return status


@contextmanager
def ros_domain() -> Iterator[int]:
    with domain_id() as domain:
        yield domain
