"""A publisher of the wrong message type on an input, from another process
(the probe), for each node of the workspace namespaced under /bike: one
warning in the log, WARN in diagnostics with the resolved topic and both
types, and a value naming the publisher's type."""

from __future__ import annotations

from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from std_msgs.msg import Float32

from .ros_graph import Probe, Process, executable, next_status, ros_domain, wait_for

NODES = {
    # name: (package, executable, its diagnostics status, an input, a wrong type for it)
    "chain_drive": ("chain_drive", "chain_drive_node", "chain_drive: model", "engine/speed", Float32),
    "engine_sim": ("motorcycle_sim", "engine_sim", "engine_sim: engine", "throttle", Float32),
    "vehicle_sim": ("motorcycle_sim", "vehicle_sim", "vehicle_sim: vehicle", "wheel/wrench", Twist),
}
TYPE_NAMES = {Float32: "std_msgs/Float32", Twist: "geometry_msgs/Twist"}
EXPECTED = {
    "engine/speed": "std_msgs/Float64",
    "throttle": "std_msgs/Float64",
    "wheel/wrench": "geometry_msgs/WrenchStamped",
}


@pytest.mark.parametrize("name", list(NODES))
def test_a_publisher_of_the_wrong_type_is_named_once_and_in_diagnostics(tmp_path: Path, name: str) -> None:
    package, program, status_name, topic, wrong = NODES[name]
    resolved = f"/bike/{topic}"
    line = f"{resolved} has a {TYPE_NAMES[wrong]} publisher; expected {EXPECTED[topic]}"
    with ros_domain() as domain:
        probe = Probe(domain, target=f"/bike/{name}")
        process = Process([executable(package, program), "--ros-args", "-r", "__ns:=/bike"], domain, tmp_path / "n.log")
        try:
            diagnostics = probe.inbox(DiagnosticArray, "/diagnostics")
            probe.publisher(wrong, resolved)

            status = next_status(diagnostics, status_name, lambda s: line in s.message, 20.0)
            assert status.level == DiagnosticStatus.WARN
            assert {kv.key: kv.value for kv in status.values}[f"wrong_type_publisher {resolved}"] == TYPE_NAMES[wrong]
            seen = diagnostics.count()
            wait_for(lambda: diagnostics.count() >= seen + 3, 10.0, "three more reports")
        finally:
            code = process.stop()
            probe.close()
        output = process.output()
        assert code == 0
        assert output.count(line) == 1, output  # warned once, though checked at every report
