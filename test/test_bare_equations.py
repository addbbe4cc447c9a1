"""The numpy path against the paper's bare equations (test/bench/bare.py),
an oracle written from the paper rather than from chain_model_py: inside
the fitted envelope, where no safeguard acts, they give the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

from .bench.bare import BareEquations, physical_points
from .bench.bench_core import check_agreement
from .conftest import model_for


@pytest.mark.parametrize(("n1", "n2"), [(16, 40), (16, 38), (18, 45), (17, 42)])
def test_numpy_path_is_the_bare_equations_inside_the_envelope(n1: int, n2: int) -> None:
    model = model_for(n1, n2)
    bare = BareEquations(model.params)
    # Several blocks' worth of points.
    w, c = physical_points(bare, model.params, 50_000, np.random.default_rng(n1 * n2))
    check_agreement(model, bare, w, c)
