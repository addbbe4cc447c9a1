"""Numeric CSV tables with named columns (``#`` starts a comment line)."""

from __future__ import annotations

import csv
import math
import os
import stat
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
    check_regular_file(path, error)
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.DictReader(row for row in f if row.strip() and not row.lstrip().startswith("#"))
            rows = list(reader)
            header = reader.fieldnames or []
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text ({exc.reason})") from None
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


def check_regular_file(path: str, error: type[ValueError] = ValueError) -> None:
    """Raise ``error`` unless ``path`` is a regular file (or missing, which
    opening reports): a FIFO would wait for a writer, a device never ends."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return
    if stat.S_ISDIR(mode):
        raise error(f"{path}: cannot read: Is a directory")
    if not stat.S_ISREG(mode):
        raise error(f"{path}: not a regular file")
