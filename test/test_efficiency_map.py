"""Map-based efficiency: a reference-pair map shifted by eq. 8's teeth terms."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from chain_model_py.efficiency_map import EfficiencyMap, EfficiencyMapError

from chain_model_py import ChainModel, ChainParams, ParameterError, load_params

from .conftest import ROOT
from .test_continuation import paper

SPEEDS = (0.0, 100.0, 250.0, 500.0, 750.0, 1000.0)
TORQUES = (20.0, 50.0, 100.0, 150.0, 200.0)


def reference_map(tmp_path: Path) -> str:
    """The 16/40 map from the paper's eq. 8, as a bench would measure it."""
    grid = tuple(tuple(paper(16, 40, w, c)[0] for c in TORQUES) for w in SPEEDS)
    path = str(tmp_path / "map.csv")
    EfficiencyMap(SPEEDS, TORQUES, grid).to_csv(path, "eq. 8 on the 16/40 pair")
    return path


def map_model(path: str, **values: object) -> ChainModel:
    return ChainModel(
        ChainParams.from_values({"model.efficiency_source": "map", "model.efficiency_map_file": path, **values})
    )


def test_map_reproduces_its_nodes_and_shifts_with_teeth(tmp_path: Path) -> None:
    path = reference_map(tmp_path)
    for sprockets in ("16-40", "18-45", "15-36"):
        by_map = map_model(path, sprocket_set=sprockets)
        n1, n2 = by_map.driving_teeth, by_map.driven_teeth
        for w in SPEEDS[1:]:
            for c in TORQUES:
                # eq. 8 is linear in the teeth terms: the shifted map at its
                # nodes is eq. 8 for the other pair.
                assert by_map.evaluate(w, c).efficiency == pytest.approx(paper(n1, n2, w, c)[0], abs=1e-8)


def test_map_interpolates_between_nodes(tmp_path: Path) -> None:
    m = map_model(reference_map(tmp_path))
    # eq. 8 is linear in speed, so bilinear interpolation is exact along speed
    assert m.evaluate(400.0, 100.0).efficiency == pytest.approx(paper(16, 40, 400.0, 100.0)[0], abs=1e-8)
    # and, along torque, where m1 C^m2 is concave, the chord lies just below
    exact = paper(16, 40, 500.0, 75.0)[0]
    assert exact - 0.005 < m.evaluate(500.0, 75.0).efficiency < exact


def test_map_is_held_at_its_edges(tmp_path: Path) -> None:
    m = map_model(reference_map(tmp_path))
    r = m.evaluate(1200.0, 300.0)
    assert r.efficiency == pytest.approx(m.evaluate(1000.0, 200.0).efficiency, abs=1e-12)
    assert any("map" in n for n in r.notes)
    arrays = m.evaluate_array(np.array([1200.0, 500.0]), np.array([300.0, 100.0]))
    assert int(arrays.flags[0]) == r.flags
    assert arrays.efficiency[1] == pytest.approx(m.evaluate(500.0, 100.0).efficiency, rel=1e-12)


def test_shipped_map_parameter_file() -> None:
    m = ChainModel(load_params(str(ROOT / "params" / "chain_drive_map.yaml")))
    assert m.efficiency_map is not None
    reference = ChainModel(ChainParams.defaults())
    for w, c in ((300.0, 100.0), (700.0, 150.0)):
        assert m.evaluate(w, c).efficiency == pytest.approx(reference.evaluate(w, c).efficiency, abs=1e-3)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("speed_rad_s,20,50\n100,0.9,0.95\n", "at least two rows"),
        ("speed_rad_s,20,50\n100,0.9,0.95\n200,0.9\n", "line 3: expected a speed and 2"),
        ("speed_rad_s,20,50\n100,0.9,abc\n200,0.9,0.9\n", "line 2: expected numbers"),
        ("speed_rad_s,50,20\n100,0.9,0.95\n200,0.9,0.9\n", "strictly increasing"),
        ("speed_rad_s,20,50\n100,0.9,1.5\n200,0.9,0.9\n", "fractions"),
    ],
)
def test_bad_map_files(tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(EfficiencyMapError, match=fragment):
        EfficiencyMap.from_csv(str(path))
    with pytest.raises(ParameterError, match=r"model\.efficiency_map_file"):
        map_model(str(path))


def test_missing_map_file_names_the_key() -> None:
    with pytest.raises(ParameterError, match=r"model\.efficiency_map_file: .*no such efficiency map"):
        map_model("/nonexistent/map.csv")


def test_csv_round_trip(tmp_path: Path) -> None:
    path = reference_map(tmp_path)
    again = EfficiencyMap.from_csv(path)
    assert again.speeds_rad_s == SPEEDS
    assert math.isclose(again.efficiency[3][2], paper(16, 40, 500.0, 100.0)[0], abs_tol=1e-9)
