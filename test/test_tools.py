"""Calibration and design tools: chain-model fit, map and select on real files."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from chain_model_py.calibration import CalibrationError, fit, read_data
from PIL import Image

from chain_model_py import ChainModel, ChainParams, load_params

from .conftest import PARAMS_FILE, ROOT, installed
from .oracle import PAPER, equations
from .ros_graph import executable

# Known constants that are not the paper's (Tables 1-3 are the starting point).
TRUE = {
    "c": 98.2,
    "m1": -0.30,
    "m2": -0.80,
    "a1": 3.9,
    "a2": 6.1,
    "c01": 0.20,
    "c1": 0.015,
    "c2": -0.003,
    "c02": 0.80,
    "c3": -0.016,
    "c4": 0.0031,
    "n": -0.08,
    "a": -7.0e-7,
    "b": 9.0e-5,
    "tc": -0.30,
    "d": 150.0,
}


def truth(k: dict[str, float], n1: float, n2: float, w: float, c: float) -> tuple[float, float, float]:
    """eta, T_s (N) and T_t (N) of the independent transcription."""
    eta, _, ts, tt = equations(k, n1, n2, w, c)
    return eta, ts, tt


def write_data(path: Path, k: dict[str, float], noise: tuple[float, float, float], seed: int = 1) -> Path:
    rng = np.random.default_rng(seed)
    lines = ["speed_rad_s,torque_Nm,driving_teeth,driven_teeth,efficiency,slack_tension_N,tight_tension_N"]
    for n1 in (16, 17, 18):
        for n2 in (38, 41, 45):
            for w in (100.0, 300.0, 500.0, 700.0, 900.0):
                for c in (30.0, 60.0, 100.0, 150.0):
                    eta, ts, tt = truth(k, n1, n2, w, c)
                    eta *= 1 + rng.normal(0, noise[0])
                    ts *= 1 + rng.normal(0, noise[1])
                    tt *= 1 + rng.normal(0, noise[2])
                    lines.append(f"{w},{c},{n1},{n2},{eta!r},{ts!r},{tt!r}")
    path.write_text("\n".join(lines) + "\n")
    return path


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [installed("chain-model"), *args], cwd=cwd, capture_output=True, text=True, timeout=120, check=False
    )


def test_fit_recovers_known_constants_within_their_noise(tmp_path: Path) -> None:
    data = read_data(str(write_data(tmp_path / "d.csv", TRUE, (1e-4, 2e-3, 2e-4))))
    result = fit(data, ChainParams.defaults())
    for key in ("c", "m1", "m2", "a1", "a2"):
        name = f"efficiency.{key}"
        assert abs(float(result.values[name]) - TRUE[key]) <= 4 * result.standard_errors[name], name
    # Eq. 12's scale and d trade off against each other, so its constants
    # are checked through what they predict, against the noise put in.
    params = ChainParams.from_values({k: v for k, v in result.values.items() if k.startswith("slack")})
    for n1 in (16, 18):
        m = ChainModel(params.with_values({"sprocket_set": "", "driving_teeth": n1, "driven_teeth": 40}))
        for w, c in ((200.0, 50.0), (800.0, 120.0)):
            assert m.evaluate(w, c).slack_tension_N == pytest.approx(truth(TRUE, n1, 40, w, c)[1], rel=4 * 2e-3)


def test_fit_of_the_papers_constants_round_trips(tmp_path: Path) -> None:
    paper = dict(PAPER)
    path = write_data(tmp_path / "paper.csv", paper, (0.0, 0.0, 0.0))
    out_file = tmp_path / "fitted.yaml"
    out = cli("fit", str(path), "-o", str(out_file))
    assert out.returncode == 0, out.stderr
    assert "max error" in out.stdout
    fitted = load_params(str(out_file))
    for key in ("c", "m1", "m2", "a1", "a2"):
        assert getattr(fitted.efficiency, key) == pytest.approx(paper[key], rel=1e-6)
    for key in ("c01", "c1", "c2", "c02", "c3", "c4"):
        assert getattr(fitted.tension_efficiency, key) == pytest.approx(paper[key], rel=1e-4, abs=1e-7)
    # and the written file is one `chain-model eval` takes as it is
    assert cli("eval", "--params", str(out_file), "--speed", "300", "--torque", "100").returncode == 0


def test_reduced_fit_has_k1_plus_k2_one(tmp_path: Path) -> None:
    path = write_data(tmp_path / "d.csv", TRUE, (0.0, 0.0, 0.0))
    result = fit(read_data(str(path)), ChainParams.defaults(), reduced=True)
    assert result.values["model.tension_efficiency_form"] == "reduced"
    assert set(k for k in result.values if k.startswith("tension_efficiency")) == {
        "tension_efficiency.c01",
        "tension_efficiency.c1",
        "tension_efficiency.c2",
    }


@pytest.mark.parametrize(
    ("mutate", "fragment"),
    [
        (lambda t: t.replace("efficiency,slack", "eff,slack", 1), "missing column(s) efficiency"),
        (lambda t: _set_field(t, 4, "nan"), "not finite"),
        (lambda t: "\n".join(t.splitlines()[:4]) + "\n", "too few"),
        (lambda t: _set_field(t, 4, "abc"), "not a number"),
        (lambda t: t.splitlines()[0] + "\n", "no data rows"),
    ],
)
def test_bad_data_is_refused_and_writes_nothing(tmp_path: Path, mutate: object, fragment: str) -> None:
    path = write_data(tmp_path / "d.csv", TRUE, (0.0, 0.0, 0.0))
    path.write_text(mutate(path.read_text()))  # type: ignore[operator]
    out_file = tmp_path / "never.yaml"
    out = cli("fit", str(path), "-o", str(out_file))
    assert out.returncode == 2
    assert fragment in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not out_file.exists()


def _set_field(text: str, index: int, value: str) -> str:
    lines = text.splitlines()
    cells = lines[1].split(",")
    cells[index] = value
    lines[1] = ",".join(cells)
    return "\n".join(lines) + "\n"


def test_efficiency_out_of_range_is_refused(tmp_path: Path) -> None:
    path = write_data(tmp_path / "d.csv", TRUE, (0.0, 0.0, 0.0))
    path.write_text(_set_field(path.read_text(), 4, "1.5"))
    with pytest.raises(CalibrationError, match="fraction"):
        read_data(str(path))


def test_few_tests_mode(tmp_path: Path) -> None:
    """a1 and a2 from three tests on top of the reference pair's map."""
    a1, a2 = 4.2, 6.0
    reference = ChainModel(ChainParams.defaults())
    rows = ["speed_rad_s,torque_Nm,driving_teeth,driven_teeth,efficiency"]
    for n1, n2 in ((17, 40), (18, 40), (16, 44)):
        eta_map = float(reference.fitted_efficiency_array(400.0, 100.0))
        d1 = 2 * math.pi / 16 - 2 * math.pi / n1
        d2 = 2 * math.pi / 40 - 2 * math.pi / n2
        rows.append(f"400,100,{n1},{n2},{eta_map + (a1 * d1 + a2 * d2) / 100!r}")
    data = tmp_path / "three.csv"
    data.write_text("\n".join(rows) + "\n")
    out_file = tmp_path / "teeth.yaml"
    out = cli(
        "fit", "--few-tests", "--params", str(ROOT / "params" / "chain_drive_map.yaml"), str(data), "-o", str(out_file)
    )
    assert out.returncode == 0, out.stderr
    fitted = load_params(str(out_file))
    assert fitted.efficiency.a1 == pytest.approx(a1, abs=0.02)  # the map interpolates
    assert fitted.efficiency.a2 == pytest.approx(a2, abs=0.02)
    one = tmp_path / "one.csv"
    one.write_text("\n".join(rows[:2]) + "\n")
    assert (
        cli(
            "fit",
            "--few-tests",
            "--params",
            str(ROOT / "params" / "chain_drive_map.yaml"),
            str(one),
            "-o",
            str(tmp_path / "x.yaml"),
        ).returncode
        == 2
    )


def image_is_drawn(path: Path, min_size: tuple[int, int] = (600, 400)) -> None:
    img = Image.open(path).convert("L")
    assert img.size[0] >= min_size[0] and img.size[1] >= min_size[1]
    pixels = np.asarray(img)
    assert pixels.std() > 20  # not blank
    assert (pixels < 128).mean() > 0.01  # lines and text drawn


@pytest.mark.parametrize("kind", ["efficiency", "teeth", "slack"])
def test_map_png_and_csv(tmp_path: Path, kind: str) -> None:
    png, csv = tmp_path / f"{kind}.png", tmp_path / f"{kind}.csv"
    out = cli(
        "map",
        "--kind",
        kind,
        "--speeds",
        "100:1000:10",
        "--torques",
        "30,100,200",
        "--png",
        str(png),
        "--csv",
        str(csv),
    )
    assert out.returncode == 0, out.stderr
    image_is_drawn(png)
    lines = csv.read_text().splitlines()
    assert len(lines) > 5 and all("nan" not in line for line in lines)


def test_map_needs_an_output() -> None:
    out = cli("map")
    assert out.returncode == 2 and "--csv" in out.stderr


def duty(path: Path) -> Path:
    t = np.linspace(0, 60, 601)
    speed = 300 + 250 * np.sin(t / 9) ** 2
    torque = 20 + 110 * np.abs(np.sin(t / 5))
    path.write_text(
        "time_s,speed_rad_s,torque_Nm\n" + "".join(f"{a},{b},{c}\n" for a, b, c in zip(t, speed, torque, strict=True))
    )
    return path


def test_select_ranks_by_energy_lost(tmp_path: Path) -> None:
    wide = ("--driving", "13..20", "--driven", "30..50")
    out = cli("select", "--final-drive-ratio", "2.3..2.6", "--duty", str(duty(tmp_path / "duty.csv")), *wide, "--json")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert rows and all(2.3 <= r["final_drive_ratio"] <= 2.6 for r in rows)
    lost = [r["energy_lost_J"] for r in rows]
    assert lost == sorted(lost)
    # Energy balance of each candidate: lost = in x (1 - mean efficiency).
    for r in rows:
        assert r["energy_lost_J"] == pytest.approx(r["energy_in_J"] * (1 - r["mean_efficiency"]), rel=1e-9)
    # The paper: efficiency rises with both teeth counts, so at one ratio the
    # larger pair loses less.
    by_pair = {(r["driving_teeth"], r["driven_teeth"]): r for r in rows}
    assert by_pair[(18, 45)]["energy_lost_J"] < by_pair[(16, 40)]["energy_lost_J"]
    assert by_pair[(16, 40)]["in_envelope"] and not by_pair[(14, 35)]["in_envelope"]
    text = cli("select", "--final-drive-ratio", "2.3..2.6", "--duty", str(tmp_path / "duty.csv"))
    assert "16/40" in text.stdout


def test_select_ranks_a_bags_engine_topics(tmp_path: Path) -> None:
    """A bag's duty cycle goes through chain-bag duty (the ROS package reads
    bags, the core does not)."""
    bag = ROOT / "bags" / "ride_cycle.mcap"
    refused = cli("select", "--final-drive-ratio", "2.3..2.6", "--duty", str(bag))
    assert refused.returncode == 2 and "chain-bag duty" in refused.stderr
    written = subprocess.run(
        [executable("chain_drive", "chain-bag"), "duty", str(bag), "-o", str(tmp_path / "ride.csv")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert written.returncode == 0, written.stderr
    out = cli(
        "select",
        "--final-drive-ratio",
        "2.3..2.6",
        "--duty",
        str(tmp_path / "ride.csv"),
        "--json",
        "--driving",
        "15..17",
        "--driven",
        "36..42",
    )
    assert out.returncode == 0, out.stderr
    assert {(r["driving_teeth"], r["driven_teeth"]) for r in json.loads(out.stdout)} >= {(16, 40), (15, 36)}


def test_select_bad_input(tmp_path: Path) -> None:
    assert cli("select", "--final-drive-ratio", "9..10", "--duty", str(duty(tmp_path / "d.csv"))).returncode == 2
    assert cli("select", "--final-drive-ratio", "abc", "--duty", str(tmp_path / "d.csv")).returncode == 2
    (tmp_path / "bad.csv").write_text("time_s,speed\n0,1\n")
    out = cli("select", "--final-drive-ratio", "2..3", "--duty", str(tmp_path / "bad.csv"))
    assert out.returncode == 2 and "missing column(s) speed_rad_s, torque_Nm" in out.stderr
    assert PARAMS_FILE.exists()
