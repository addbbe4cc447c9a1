"""The launch files, read as Python (launch and launch_ros have no PyPI
wheels, so a real `ros2 launch` cannot run here): every argument the
README names is declared, lockstep reaches every node of the graph, and
what they import from the packages exists."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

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
