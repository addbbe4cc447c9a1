"""Numeric CSV tables with named columns (``#`` starts a comment line)."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from .textfile import TextFileError, read_text

MAX_TABLE_BYTES = 64 << 20
"""Largest CSV table read, bytes (a million rows of a few columns)."""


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
        text = read_text(path, "table", MAX_TABLE_BYTES)
    except TextFileError as exc:
        raise error(str(exc)) from None
    try:
        lines = text.splitlines(keepends=True)
        reader = csv.DictReader(row for row in lines if row.strip() and not row.lstrip().startswith("#"))
        rows = list(reader)
        header = reader.fieldnames or []
    except csv.Error as exc:
        raise error(f"{path}: not a CSV table ({exc})") from None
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
