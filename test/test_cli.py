"""`chain-model` as installed by colcon, run the way a user runs it."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from chain_model_py.efficiency_map import EfficiencyMap

from .conftest import PARAMS_FILE, ROOT, installed

EVAL_KEYS = {
    "efficiency",
    "tension_efficiency",
    "slack_tension_N",
    "tight_tension_N",
    "ideal_tension_N",
    "wheel_torque_Nm",
    "wheel_speed_rad_s",
    "driving_pitch_radius_m",
    "driven_pitch_radius_m",
    "loss_power_W",
    "driving_loss_power_W",
    "driven_loss_power_W",
    "extrapolated",
    "notes",
}


def run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [installed("chain-model"), *args], check=False, cwd=cwd, capture_output=True, text=True, timeout=60
    )


def test_eval_json_table5() -> None:
    out = run("eval", "--driving-teeth", "20", "--driven-teeth", "20", "--speed", "308", "--torque", "121", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == EVAL_KEYS
    assert 100 * data["efficiency"] == pytest.approx(96.718, abs=5e-4)
    assert data["tight_tension_N"] == pytest.approx(2593.27, abs=5e-3)
    assert data["driving_pitch_radius_m"] == pytest.approx(0.050740, abs=5e-7)
    assert data["extrapolated"] is True
    assert len(data["notes"]) == 2


def test_eval_default_params_is_the_reference_pair() -> None:
    data = json.loads(run("eval", "--speed", "300", "--torque", "100", "--json").stdout)
    assert data["slack_tension_N"] == pytest.approx(184.60, abs=5e-3)
    assert data["wheel_speed_rad_s"] == pytest.approx(120.0)
    assert data["extrapolated"] is False and data["notes"] == []


def test_eval_outside_the_working_copy_uses_the_built_in_defaults(tmp_path: Path) -> None:
    data = json.loads(run("eval", "--speed", "300", "--torque", "100", "--json", cwd=tmp_path).stdout)
    assert data["tight_tension_N"] == pytest.approx(2580.00, abs=5e-3)


def test_eval_text_output_engine_braking() -> None:
    out = run("eval", "--params", str(PARAMS_FILE), "--speed", "500", "--torque", "-40")
    assert out.returncode == 0
    assert "wheel torque" in out.stdout
    assert "note: wheel drives the engine" in out.stdout


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("eval", "--speed", "nan", "--torque", "1"), "--speed: must be a finite number"),
        (("eval", "--speed", "fast", "--torque", "1"), "--speed: 'fast' is not a number"),
        (("eval", "--speed", "1", "--torque", "inf"), "--torque: must be a finite number"),
        (("eval", "--speed", "1", "--torque", "1", "--driving-teeth", "0"), "--driving-teeth: must be between"),
        (("eval", "--speed", "1", "--torque", "1", "--driven-teeth", "x"), "--driven-teeth: 'x' is not a whole"),
        (("eval", "--speed", "1", "--torque", "1", "--params", "/no/such.yaml"), "no such parameter file"),
        (("eval", "--speed", "1e7", "--torque", "1"), "exceeds limits.max_speed"),
        (("eval", "--torque", "1"), "required: --speed"),
        (("geometry", "--driving-teeth", "16", "--driven-teeth", "40", "--links", "20"), "too short"),
        (("bogus",), "invalid choice"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(args: tuple[str, ...], fragment: str) -> None:
    out = run(*args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert fragment in lines[0]
    assert out.stdout == ""


def test_malformed_params_file_names_file_and_key(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(PARAMS_FILE.read_text().replace("m2: -0.90772", "m2: 2.5"))
    out = run("eval", "--params", str(bad), "--speed", "1", "--torque", "1")
    assert out.returncode == 2
    assert out.stderr.strip() == f"chain-model: {bad}: efficiency.m2: must be between -5 and 0.999 (got 2.5)"


def test_geometry_json() -> None:
    out = run("geometry", "--driving-teeth", "16", "--driven-teeth", "40", "--links", "120", "--json")
    data = json.loads(out.stdout)
    assert data["center_distance_m"] * 1000 == pytest.approx(727.6, abs=0.5)
    assert data["velocity_ratio"] == 0.4 and data["final_drive_ratio"] == 2.5
    without = json.loads(run("geometry", "--driving-teeth", "16", "--driven-teeth", "40", "--json").stdout)
    assert "center_distance_m" not in without


def test_help_lists_the_commands() -> None:
    out = run("--help")
    assert out.returncode == 0
    for command in ("eval", "geometry", "cases", "map", "fit", "select", "params"):
        assert command in out.stdout


def test_cases_table() -> None:
    out = run("cases")
    assert out.returncode == 0
    assert "Table 5" in out.stdout and "engine braking" in out.stdout
    assert "nan" not in out.stdout.lower()


def test_map_csv_is_read_back(tmp_path: Path) -> None:
    path = tmp_path / "m.csv"
    out = run("map", "--speeds", "100:500:5", "--torques", "20,100,200", "--csv", str(path))
    assert out.returncode == 0, out.stderr
    table = EfficiencyMap.from_csv(str(path))
    assert table.speeds_rad_s == (100.0, 200.0, 300.0, 400.0, 500.0)
    assert table.efficiency[2][1] == pytest.approx(0.96972, abs=5e-6)  # worked value at 300 rad/s, 100 N*m


def test_shipped_map_is_current(tmp_path: Path) -> None:
    """params/efficiency_map_16_40.csv is what its own header command writes."""
    shipped = ROOT / "params" / "efficiency_map_16_40.csv"
    command = shipped.read_text().splitlines()[1].removeprefix("# written by: chain-model ").split()
    command[command.index("--csv") + 1] = str(tmp_path / "again.csv")
    assert run(*command).returncode == 0
    assert (tmp_path / "again.csv").read_text().splitlines()[2:] == shipped.read_text().splitlines()[2:]


def test_params_writes_the_shipped_file(tmp_path: Path) -> None:
    out = run("params")
    assert out.returncode == 0 and out.stdout == PARAMS_FILE.read_text()
    target = tmp_path / "mine.yaml"
    assert run("params", "-o", str(target)).returncode == 0
    assert target.read_text() == out.stdout
    missing = run("params", "-o", str(tmp_path / "no" / "such.yaml"))
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "such.yaml" in missing.stderr
