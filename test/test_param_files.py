"""Parameter files and parameter types as a newcomer meets them, on the real
executables: a namespaced node reads a file keyed ``/**``; one keyed for
another node name is warned about, naming both; the project's reader
matches keys as rcl does (the running node is the oracle); an integer for
a double works on -p, in a file and over the parameter services, and other
wrong types are refused in one line that says the fix; a typo is warned
about alike by the node and chain-model."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from chain_model_py.paramfile import parameter_file_text, read_parameter_file
from chain_model_py.specs import DEFAULT_VALUES, NODE_PARAMETER_NAMES

from .conftest import PARAMS_FILE, ROOT, installed
from .ros_graph import Probe, Process, executable, ros_domain, wait_for

PACKAGES = {"chain_drive": "chain_drive", "engine_sim": "motorcycle_sim", "vehicle_sim": "motorcycle_sim"}
EXECUTABLES = {"chain_drive": "chain_drive_node", "engine_sim": "engine_sim", "vehicle_sim": "vehicle_sim"}


class Started:
    """A node's process, namespaced or not, and a probe aimed at it."""

    def __init__(self, domain: int, log: Path, name: str, namespace: str, *ros_args: str) -> None:
        args = [executable(PACKAGES[name], EXECUTABLES[name]), "--ros-args"]
        if namespace:
            args += ["-r", f"__ns:={namespace}"]
        self.process = Process([*args, *ros_args], domain, log)
        self.probe = Probe(domain, target=f"{namespace}/{name}")

    def ready(self) -> None:
        """Its parameter service answers (the node is up and declared)."""
        self.probe.get_parameters("use_sim_time")

    def stop(self) -> tuple[int, str]:
        code = self.process.stop()
        self.probe.close()
        return code, self.process.output()


@pytest.fixture
def domain() -> Iterator[int]:
    with ros_domain() as d:
        yield d


def write(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


def exits(domain: int, log: Path, name: str, *ros_args: str) -> tuple[int, str]:
    """Run a node that should refuse to start: its status and output."""
    args = [executable(PACKAGES[name], EXECUTABLES[name]), "--ros-args", *ros_args]
    process = Process(args, domain, log)
    try:
        process.popen.wait(60)
    finally:
        code = process.stop()
    return code, process.output()


# -- the files the project ships and writes ---------------------------------------


def test_shipped_and_written_files_are_keyed_for_every_node() -> None:
    for path in sorted((ROOT / "params").glob("*.yaml")):
        assert list(yaml.safe_load(path.read_text())) == ["/**"], path
    assert list(yaml.safe_load(parameter_file_text(DEFAULT_VALUES, "header"))) == ["/**"]
    written = subprocess.run([installed("chain-model"), "params"], capture_output=True, text=True, check=True)
    assert written.stdout == PARAMS_FILE.read_text()  # make params wrote the shipped file; nobody edited it


def test_the_node_parameter_names_of_the_core_are_the_nodes() -> None:
    from chain_drive.ros_params import NODE_SPECS, RCLPY_PARAMETERS

    assert set(NODE_PARAMETER_NAMES) == set(NODE_SPECS) | RCLPY_PARAMETERS


# -- namespaces --------------------------------------------------------------------


@pytest.mark.parametrize("name", ["chain_drive", "engine_sim", "vehicle_sim"])
def test_a_namespaced_node_reads_a_wildcard_file_and_warns_about_another_nodes(
    domain: int, tmp_path: Path, name: str
) -> None:
    """The same values keyed ``/**:`` and keyed by the bare node name: under
    /bike the first applies, the second gives the defaults and one warning
    that names both fully qualified names and the two keys that would work."""
    value = {"chain_drive": 2.5, "engine_sim": 0.75, "vehicle_sim": 0.75}[name]
    key = {"chain_drive": "input_timeout", "engine_sim": "max_step", "vehicle_sim": "max_step"}[name]
    body = f"  ros__parameters:\n    {key}: {value}\n"
    wildcard = write(tmp_path / "wild.yaml", "/**:\n" + body)
    bare = write(tmp_path / "mine.yaml", f"{name}:\n" + body)

    node = Started(domain, tmp_path / "wild.log", name, "/bike", "--params-file", wildcard)
    try:
        node.ready()
        assert node.probe.get_parameters(key) == [value]
    finally:
        code, output = node.stop()
    assert code == 0 and "none for this node" not in output, output

    node = Started(domain, tmp_path / "bare.log", name, "/bike", "--params-file", bare)
    try:
        node.ready()
        default = 0.5 if name == "chain_drive" else 1.0
        assert node.probe.get_parameters(key) == [default]
        warning = (
            f"{bare} has parameters for /{name} but none for this node, /bike/{name}: "
            f'key them "/**:" or "/bike/{name}:"'
        )
        wait_for(lambda: warning in node.process.output(), what="the warning")
    finally:
        code, output = node.stop()
    assert code == 0 and output.count("none for this node") == 1, output


def test_the_reader_matches_keys_as_rcl_does(domain: int, tmp_path: Path) -> None:
    """Keys of every form, each setting its own parameter, and two matching
    keys setting the same one: what the running node /bike/chain_drive took
    from rcl is what read_parameter_file gives for it."""
    entries: dict[str, dict[str, object]] = {
        "/**": {"wheel_joint": "a", "stale_fade_time": 1.0},
        "chain_drive": {"wheel_frame_id": "b"},
        "/chain_drive": {"engine_frame_id": "c"},
        "/bike/chain_drive": {"swingarm_frame_id": "d", "stale_fade_time": 2.0},
        "bike/chain_drive": {"engine_joint": "e"},
        "/*/chain_drive": {"hub_joint": "f", "stale_fade_time": 3.0},
        "/**/chain_drive": {"swingarm_joint": "g"},
        "/bike/*": {"input_timeout": 4.0},
        "/*": {"wheel_joint": "h"},
        "/other/chain_drive": {"qos_depth": 7},
    }
    path = write(
        tmp_path / "keys.yaml", yaml.safe_dump({k: {"ros__parameters": v} for k, v in entries.items()}, sort_keys=False)
    )
    names = sorted({n for v in entries.values() for n in v})
    node = Started(domain, tmp_path / "keys.log", "chain_drive", "/bike", "--params-file", path)
    try:
        node.ready()
        running = dict(zip(names, node.probe.get_parameters(*names), strict=True))
    finally:
        node.stop()
    from chain_drive.ros_params import DEFAULTS

    read = {n: read_parameter_file(path, "chain_drive", "/bike").get(n, DEFAULTS[n]) for n in names}
    assert read == running
    assert running["stale_fade_time"] == 3.0 and running["wheel_frame_id"] == DEFAULTS["wheel_frame_id"]


# -- an integer for a double --------------------------------------------------------


CASES = {
    # node: (a double given an integer, its new integer, an integer parameter and a fraction for it, the fix)
    "chain_drive": (
        "drive.cush_stiffness",
        2000,
        3000,
        "qos_depth",
        17.5,
        "qos_depth is an integer: write a whole number, 17 or 18",
    ),
    "engine_sim": (
        "clutch_capacity_Nm",
        400,
        500,
        "initial_gear",
        2.5,
        "initial_gear is an integer: write a whole number, 2 or 3",
    ),
    "vehicle_sim": ("mass_kg", 250, 260, "limits.max_hub_torque_Nm", None, ""),
}


@pytest.mark.parametrize("name", ["chain_drive", "engine_sim", "vehicle_sim"])
def test_an_integer_is_a_double_on_the_command_line_in_a_file_and_over_the_services(
    domain: int, tmp_path: Path, name: str
) -> None:
    double, given, later, _, _, _ = CASES[name]
    group, _, leaf = double.rpartition(".")
    nested = f"    {group}:\n      {leaf}: {given}\n" if group else f"    {double}: {given}\n"
    path = write(tmp_path / "ints.yaml", "/**:\n  ros__parameters:\n" + nested)
    for how, args in (("p", ("-p", f"{double}:={given}")), ("file", ("--params-file", path))):
        node = Started(domain, tmp_path / f"{how}.log", name, "", *args)
        try:
            node.ready()
            (stored,) = node.probe.get_parameters(double)
            assert type(stored) is float and stored == float(given), how
            if how == "p":
                assert node.probe.set_parameters(**{double: later})[0].successful
                assert node.probe.get_parameters(double) == [float(later)]
                assert node.probe.set_parameters_atomically(**{double: later + 1}).successful
                (stored,) = node.probe.get_parameters(double)
                assert type(stored) is float and stored == float(later + 1)
                refused = node.probe.set_parameters(**{double: "fast"})[0]
                assert not refused.successful
                assert refused.reason.startswith(f"{double} is a number: write a value such as ")
                assert "\n" not in refused.reason
                refused = node.probe.set_parameters_atomically(**{double: True})
                assert not refused.successful and refused.reason.startswith(f"{double} is a number: write")
        finally:
            code, output = node.stop()
        assert code == 0 and "Traceback" not in output, output


@pytest.mark.parametrize("name", ["chain_drive", "engine_sim"])
def test_a_fraction_for_an_integer_is_refused_in_one_line(domain: int, tmp_path: Path, name: str) -> None:
    _, _, _, integer, fraction, fix = CASES[name]
    code, output = exits(domain, tmp_path / "frac.log", name, "-p", f"{integer}:={fraction}")
    assert code == 1
    lines = output.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith(fix), output


def test_a_wrong_type_over_the_service_says_the_fix(domain: int, tmp_path: Path) -> None:
    node = Started(domain, tmp_path / "svc.log", "chain_drive", "")
    try:
        node.ready()
        refused = node.probe.set_parameters(input_timeout="2")[0]
        assert (refused.successful, refused.reason) == (False, "input_timeout is a number: write 2.0, without quotes")
        refused = node.probe.set_parameters(qos_depth=17.5)[0]
        assert (refused.successful, refused.reason) == (
            False,
            "qos_depth is an integer: write a whole number, 17 or 18",
        )
        assert node.probe.get_parameters("input_timeout", "qos_depth") == [0.5, 10]
    finally:
        node.stop()


# -- typos ---------------------------------------------------------------------------


def test_typos_are_warned_about_alike_by_the_node_and_chain_model(domain: int, tmp_path: Path) -> None:
    path = write(
        tmp_path / "typos.yaml",
        "/**:\n  ros__parameters:\n    driving_teth: 17\n    efficency:\n      c: 98.0\n",
    )
    expected = [
        "ignoring unknown parameter 'driving_teth' (did you mean 'driving_teeth'?)",
        "ignoring unknown parameter 'efficency.c' (did you mean 'efficiency.c'?)",
    ]
    cli = subprocess.run(
        [installed("chain-model"), "eval", "--params", path, "--speed", "100", "--torque", "50"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert cli.returncode == 0, cli.stderr
    assert cli.stderr.splitlines() == [f"chain-model: warning: {path}: {line}" for line in expected]
    node = Started(domain, tmp_path / "typos.log", "chain_drive", "", "--params-file", path)
    try:
        node.ready()
    finally:
        _, output = node.stop()
    warned = [line.split("]: ", 1)[1] for line in output.splitlines() if "ignoring unknown parameter" in line]
    assert warned == expected


@pytest.mark.parametrize(
    ("kind", "value", "default", "typed", "refusal"),
    [
        ("float", 2000, 5000.0, 2000.0, ""),
        ("float", 2.5, 5000.0, 2.5, ""),
        ("float", "2000", 5000.0, None, "x is a number: write 2000.0, without quotes"),
        ("float", "fast", 5000.0, None, "x is a number: write a value such as 5000.0"),
        ("float", "nan", 5000.0, None, "x is a number: write a value such as 5000.0"),
        ("float", "1e400", 5000.0, None, "x is a number: write a value such as 5000.0"),
        ("float", True, 5000.0, None, "x is a number: write a value such as 5000.0"),
        ("int", 17, 16, 17, ""),
        ("int", 17.5, 16, None, "x is an integer: write a whole number, 17 or 18"),
        ("int", 17.0, 16, None, "x is an integer: write 17"),
        ("int", False, 16, None, "x is an integer: write a value such as 16"),
        ("bool", "true", False, None, "x is true or false: write a value such as false"),
        ("str", True, "z", None, "x is a string: write it in quotes"),
        ("float[]", [100, 200.5], [1.0], [100.0, 200.5], ""),
        ("int[]", [16, 17.0], [16, 15], None, "x is a list of integers: write [16, 15]"),
        ("str[]", "16-40", ["16-40"], None, "x is a list of strings: write ['16-40']"),
    ],
)
def test_types_taken_and_refused(kind: str, value: object, default: object, typed: object, refusal: str) -> None:
    from chain_drive.node_params import ParameterTypeError, typed_value

    if refusal:
        with pytest.raises(ParameterTypeError) as info:
            typed_value("x", kind, value, default)
        assert str(info.value).startswith(refusal)
    else:
        result = typed_value("x", kind, value, default)
        assert result == typed and type(result) is type(typed)
        if isinstance(result, list) and isinstance(typed, list):
            assert [type(v) for v in result] == [type(t) for t in typed]
