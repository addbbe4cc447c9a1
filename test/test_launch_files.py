"""The launch files, read as Python (launch and launch_ros have no PyPI
wheels, so a real `ros2 launch` cannot run here): every argument the
README and docs/ name is declared, lockstep reaches every node of the graph, what
they import from the packages exists and is light, a namespaced launch
applies its parameter files, the recording is named by the launch's start,
and the packages declare launch and launch_ros."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import time
from pathlib import Path
from xml.etree import ElementTree

import pytest
from chain_model_py.paramfile import read_parameter_file

ROOT = Path(__file__).resolve().parent.parent
LAUNCH = {
    "chain_drive": ROOT / "ros_ws/src/chain_drive/launch/chain_drive.launch.py",
    "closed_loop": ROOT / "ros_ws/src/motorcycle_sim/launch/closed_loop.launch.py",
}


def calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, "id", getattr(n.func, "attr", None)) == name
    ]


def declared(tree: ast.AST) -> set[str]:
    return {
        c.args[0].value
        for c in calls(tree, "DeclareLaunchArgument")
        if c.args and isinstance(c.args[0], ast.Constant) and isinstance(c.args[0].value, str)
    }


@pytest.mark.parametrize(
    ("name", "arguments"),
    [
        ("chain_drive", {"params_file", "namespace", "use_sim_time", "lockstep"}),
        ("closed_loop", {"driving_teeth", "driven_teeth", "cush_stiffness", "lockstep", "rider_bag", "record", "bag"}),
    ],
)
def test_the_launch_files_declare_their_arguments(name: str, arguments: set[str]) -> None:
    tree = ast.parse(LAUNCH[name].read_text())
    assert arguments <= declared(tree)
    lockstep = next(c for c in calls(tree, "DeclareLaunchArgument") if c.args[0].value == "lockstep")  # type: ignore[attr-defined]
    keywords = {k.arg: k.value for k in lockstep.keywords}
    assert ast.literal_eval(keywords["default_value"]) == "false"
    assert ast.literal_eval(keywords["choices"]) == ["true", "false"]


def test_lockstep_reaches_every_node_of_the_graph_and_the_conductor_awaits_them() -> None:
    text = LAUNCH["closed_loop"].read_text()
    tree = ast.parse(text)
    nodes = calls(tree, "Node")
    assert len(nodes) == 3
    for node in nodes:
        assert "timing" in ast.unparse(node), ast.unparse(node)  # {"use_sim_time": lockstep, "lockstep": lockstep}
    play = [c for c in calls(tree, "ExecuteProcess") if "'play'" in ast.unparse(c)]
    assert len(play) == 1 and "--lockstep" in ast.unparse(play[0]) and "GRAPH_AWAITED" in ast.unparse(play[0])
    from chain_drive.conductor import GRAPH_AWAITED
    from motorcycle_sim.topics import TICK_HZ

    assert GRAPH_AWAITED == ("/wheel/wrench", "/engine/twist", "/hub/twist") and TICK_HZ == 1000.0
    bag = ROOT / "ros_ws/src/motorcycle_sim/bags/closed_loop_launch.mcap"
    assert bag.is_file()  # the default rider_bag, installed from the repository's bags/


def test_the_closed_loop_launch_imports_nothing_heavy() -> None:
    """What closed_loop.launch.py imports from the packages loads neither
    matplotlib nor mcap: generating the description (record:=false or
    not) costs no plotting or bag library."""
    tree = ast.parse(LAUNCH["closed_loop"].read_text())
    modules = sorted(
        n.module
        for n in ast.walk(tree)
        if isinstance(n, ast.ImportFrom) and n.module and n.module.split(".")[0] in ("chain_drive", "motorcycle_sim")
    )
    assert "motorcycle_sim.topics" in modules and "motorcycle_sim.demo" not in modules
    code = f"import sys; import {', '.join(modules)}; print([m for m in ('matplotlib', 'mcap') if m in sys.modules])"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "[]"


def test_the_recording_is_named_by_the_launchs_start() -> None:
    from motorcycle_sim.topics import recording_name

    tree = ast.parse(LAUNCH["closed_loop"].read_text())
    bag = next(c for c in calls(tree, "DeclareLaunchArgument") if c.args[0].value == "bag")  # type: ignore[attr-defined]
    assert ast.unparse({k.arg: k.value for k in bag.keywords}["default_value"]) == "recording_name()"
    at = time.strptime("2026-12-18 01:02:03", "%Y-%m-%d %H:%M:%S")
    assert recording_name(at) == "closed_loop_2026_12_18-01_02_03.mcap"  # ros2 bag record's pattern
    assert re.fullmatch(r"closed_loop_\d{4}_\d\d_\d\d-\d\d_\d\d_\d\d\.mcap", recording_name())


def test_a_namespaced_launch_applies_its_parameter_files() -> None:
    """chain_drive.launch.py gives the node its namespace and the params_file
    (the shipped one by default), and the launch's files are keyed so that
    the nodes read them in any namespace (test_param_files runs a
    namespaced node on such a file)."""
    tree = ast.parse(LAUNCH["chain_drive"].read_text())
    (node,) = calls(tree, "Node")
    keywords = {k.arg: ast.unparse(k.value) for k in node.keywords}
    assert keywords["namespace"] == "LaunchConfiguration('namespace')"
    assert keywords["parameters"].startswith("[LaunchConfiguration('params_file')")
    shipped = ROOT / "params"
    for name, file in (
        ("chain_drive", "chain_drive.yaml"),
        ("engine_sim", "engine_sim.yaml"),
        ("vehicle_sim", "vehicle_sim.yaml"),
    ):
        path = str(shipped / file)
        assert read_parameter_file(path, name, "/bike") == read_parameter_file(path, name, "/")
    closed = ast.unparse(ast.parse(LAUNCH["closed_loop"].read_text()))
    assert "'engine_sim.yaml'" in closed and "'vehicle_sim.yaml'" in closed


@pytest.mark.parametrize("package", ["chain_drive", "motorcycle_sim"])
def test_the_packages_declare_what_their_launch_files_import(package: str) -> None:
    manifest = ElementTree.parse(ROOT / "ros_ws" / "src" / package / "package.xml").getroot()
    assert {"launch", "launch_ros"} <= {e.text for e in manifest.iter("exec_depend")}
