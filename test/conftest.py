"""Shared fixtures: the repository's paths and the default model."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
from hypothesis import settings

from chain_model_py import ChainModel, ChainParams, load_params

if TYPE_CHECKING:
    from .node_graph import Graph

# Examples take microseconds; a deadline would only measure a busy host.
settings.register_profile("chain_drive", deadline=None)
settings.load_profile("chain_drive")

ROOT = Path(__file__).resolve().parent.parent
PARAMS_FILE = ROOT / "params" / "chain_drive.yaml"


@pytest.fixture(scope="session")
def default_params() -> ChainParams:
    return load_params(str(PARAMS_FILE))


@pytest.fixture(scope="session")
def default_model(default_params: ChainParams) -> ChainModel:
    return ChainModel(default_params)


def model_for(driving_teeth: int, driven_teeth: int, **values: object) -> ChainModel:
    """The default constants with custom sprockets (and any other values)."""
    params = ChainParams.from_values(
        {"sprocket_set": "", "driving_teeth": driving_teeth, "driven_teeth": driven_teeth, "chain_links": 200, **values}
    )
    return ChainModel(params)


def installed(executable: str) -> str:
    """An executable of the colcon install, as `make test` puts it on PATH."""
    for folder in os.environ.get("PATH", "").split(os.pathsep):
        candidate = Path(folder) / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    pytest.fail(f"{executable} is not on PATH: run the tests with `make test`, which builds and sources ros_ws")


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[Graph]:
    """chain_drive_node (started by the test) and a probe on a private DDS
    domain; ROS is imported only by the tests that ask for it."""
    from .node_graph import Graph
    from .ros_graph import ros_domain

    with ros_domain() as domain:
        g = Graph(domain, tmp_path)
        try:
            yield g
        finally:
            g.close()
