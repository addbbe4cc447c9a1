"""The node under test as a user runs it, and a probe on its private
domain: shared by the tests that drive chain_drive_node over DDS."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from chain_drive.scenarios import OUTPUTS
from chain_model_py.model import ChainResult
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from chain_model_py import ChainModel, ChainParams

from .ros_graph import Inbox, Probe, Process, executable, next_status, wait_for

FLOAT_OUTPUTS = OUTPUTS  # topic -> ChainResult/ChainState field


PATIENT = ("-p", "input_timeout:=10.0")
"""For a test that reads a report's level or message for another cause: a
pause of the 50 Hz feed on a busy host (0.5 s, the default timeout) would
make it the stale inputs' warning instead."""


class Graph:
    """The node under test and a probe on its domain."""

    def __init__(self, domain: int, tmp_path: Path) -> None:
        self.domain = domain
        self.tmp_path = tmp_path
        self.process: Process | None = None
        self.probe = Probe(domain)
        self.outputs: dict[str, Inbox[Any]] = {}
        self.pub_speed = self.probe.publisher(Float64, "engine/speed")
        self.pub_torque = self.probe.publisher(Float64, "engine/torque")
        self.diagnostics = self.probe.inbox(DiagnosticArray, "/diagnostics")
        for topic in FLOAT_OUTPUTS:
            self.outputs[topic] = self.probe.inbox(Float64, topic)
        self.wrench = self.probe.inbox(WrenchStamped, "wheel/wrench")
        self.twist = self.probe.inbox(TwistStamped, "wheel/twist")
        self.joint = self.probe.inbox(JointState, "wheel/joint_state")
        self._sender: Callable[[], None] | None = None
        self._sending = threading.Lock()
        self._running = True
        self._driver = threading.Thread(target=self._drive, daemon=True)
        self._driver.start()

    def _drive(self) -> None:
        """Publish the current inputs at 50 Hz, as an engine model would."""
        while self._running:
            with self._sending:
                if self._sender is not None:
                    self._sender()
            time.sleep(0.02)

    def drive(self, sender: Callable[[], None] | None) -> None:
        """Publish with ``sender`` from now on (None: stop); a send in
        progress ends first, so that nothing of the last sender's follows."""
        with self._sending:
            self._sender = sender

    def start(self, *ros_args: str) -> Process:
        args = [executable("chain_drive", "chain_drive_node")]
        if ros_args:
            args += ["--ros-args", *ros_args]
        self.process = Process(args, self.domain, self.tmp_path / "node.log")
        return self.process

    def send(self, speed: float, torque: float) -> None:
        self.pub_speed.publish(Float64(data=speed))
        self.pub_torque.publish(Float64(data=torque))

    def value(self, topic: str) -> float | None:
        msg = self.outputs[topic].last()
        return None if msg is None else msg.data

    def settle(self, expected: ChainResult, send: Callable[[], None] | None = None, timeout: float = 15.0) -> None:
        """Drive the node with the inputs (and keep driving it) until every
        float output shows ``expected``."""
        self.drive(send or (lambda: self.send(expected.speed_rad_s, expected.torque_Nm)))

        def matches() -> bool:
            return all(
                (v := self.value(topic)) is not None and v == pytest.approx(getattr(expected, field), rel=1e-9)
                for topic, field in FLOAT_OUTPUTS.items()
            )

        wait_for(matches, timeout, f"outputs for {expected.speed_rad_s} rad/s, {expected.torque_Nm} N*m")

    def status(
        self, predicate: Callable[[DiagnosticStatus], bool] = lambda s: True, timeout: float = 10.0
    ) -> DiagnosticStatus:
        return next_status(self.diagnostics, "chain_drive: model", predicate, timeout)

    def close(self) -> int | None:
        self._running = False
        self._driver.join(timeout=5)
        code = self.process.stop() if self.process else None
        self.probe.close()
        return code


def core(speed: float, torque: float, **values: Any) -> ChainResult:
    return ChainModel(ChainParams.from_values(values)).evaluate(speed, torque)


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}
