"""Numeric CSV tables with named columns (``#`` starts a comment line)."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt


def read_columns(
    path: str,
    required: Sequence[str],
    optional: Sequence[str] = (),
    error: type[ValueError] = ValueError,
) -> dict[str, npt.NDArray[np.float64]]:
    """The required columns, and the optional ones present, as float arrays.
    Raises ``error`` naming the file, and the line and column of a value
    that is not a finite number."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.DictReader(row for row in f if row.strip() and not row.lstrip().startswith("#"))
            rows = list(reader)
            header = reader.fieldnames or []
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None
    missing = [c for c in required if c not in header]
    if missing:
        raise error(f"{path}: missing column(s) {', '.join(missing)} (need {', '.join(required)})")
    names = [*required, *(c for c in optional if c in header)]
    columns: dict[str, list[float]] = {c: [] for c in names}
    for line, row in enumerate(rows, 2):
        for name, column in columns.items():
            text = (row.get(name) or "").strip()
            try:
                value = float(text)
            except ValueError:
                raise error(f"{path}: line {line}: {name} is not a number ({text!r})") from None
            if not math.isfinite(value):
                raise error(f"{path}: line {line}: {name} is not finite ({text!r})")
            column.append(value)
    return {name: np.array(values, dtype=np.float64) for name, values in columns.items()}
