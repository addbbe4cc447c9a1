"""Command-line arguments shared by ``chain-model`` and ``chain-bag``:
one-line usage errors and argparse types that apply the spec table's
ranges."""

from __future__ import annotations

import argparse
import itertools
import math
import re
import sys
from collections.abc import Callable
from typing import Any, NoReturn

import numpy as np

from .specs import PARAMETER_SPECS, ParameterError

DAMAGED = 3
"""Exit status of a command that ran on the readable part of a damaged file."""
# Grids beyond these take more memory or time than a design map is worth:
# about 200 bytes a point for the efficiency and slack maps, and a model
# built for every (speed, torque, teeth) combination of the teeth map.
MAX_GRID_POINTS = 1_000_000
MAX_TEETH_EVALUATIONS = 20_000


class UsageError(Exception):
    """Bad command-line input: reported on one line, exit status 2."""


class OneLineParser(argparse.ArgumentParser):
    """Reports bad arguments as a UsageError, for one line and exit 2, and
    takes ``--angles -30:10:9`` as a value: whatever starts with a minus and
    a digit is one, not only a plain negative number (argparse's own rule
    before Python 3.13)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?[0-9]")

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number (got {text!r})")
    return value


def bounded_float(low: float, high: float, low_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number in [low, high] (or (low, high])."""

    def parse(text: str) -> float:
        value = finite_float(text)
        if value < low or value > high or (low_open and value == low):
            within = f"in ({low:g}, {high:g}]" if low_open else f"between {low:g} and {high:g}"
            raise argparse.ArgumentTypeError(f"must be {within} (got {text!r})")
        return value

    return parse


def whole(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def positive_count(text: str) -> int:
    value = whole(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be 1 or more (got {text!r})")
    return value


def ranged(name: str, convert: Callable[[str], Any]) -> Callable[[str], Any]:
    """An argparse type that applies the parameter spec's range."""
    spec = PARAMETER_SPECS[name]

    def parse(text: str) -> Any:
        value = convert(text)
        try:
            return spec.check(value)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(exc.message) from None

    return parse


teeth_driving = ranged("driving_teeth", whole)
teeth_driven = ranged("driven_teeth", whole)
links_type = ranged("chain_links", whole)
pitch_type = ranged("pitch", finite_float)


def grid(text: str) -> tuple[float, ...]:
    """``START:STOP:COUNT`` (inclusive, evenly spaced) or ``A,B,C``: at least
    two values, increasing."""
    return _values(text, 2)


def points(text: str) -> tuple[float, ...]:
    """As :func:`grid`, or a single value ``A``: for a map that may be a
    line across the other axis."""
    return _values(text, 1)


def _values(text: str, minimum: int) -> tuple[float, ...]:
    form = "START:STOP:COUNT (COUNT >= 2) or A,B,C" + (" or A" if minimum == 1 else "")
    values: tuple[float, ...]
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            values, n = (float(start), float(stop)), int(count)
            if n < 2:
                raise ValueError
        else:
            values = tuple(float(x) for x in text.split(","))
            n = len(values)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {form}") from None
    if n > MAX_GRID_POINTS:
        raise argparse.ArgumentTypeError(f"{text!r}: at most {MAX_GRID_POINTS} values")

    def check(values: tuple[float, ...]) -> None:
        if not all(math.isfinite(v) for v in values) or any(b <= a for a, b in itertools.pairwise(values)):
            raise argparse.ArgumentTypeError(f"{text!r}: the values must be finite and increasing")
        if len(values) < minimum:
            raise argparse.ArgumentTypeError(
                f"{text!r}: need at least two values, as START:STOP:COUNT or A,B (e.g. -20:20:41)"
            )

    # The ends are checked before linspace, which would warn about inf on
    # lines of its own; the spread values after, for steps that underflow.
    check(values)
    if len(values) < n:
        with np.errstate(over="ignore", invalid="ignore"):  # a spread beyond float's range: refused below
            values = tuple(float(x) for x in np.linspace(values[0], values[1], n))
        check(values)
    return values


def teeth_range(parameter: str) -> Callable[[str], tuple[int, int]]:
    """An argparse type: ``A..B`` whole numbers within the parameter's range."""
    spec = PARAMETER_SPECS[parameter]
    low, high = int(spec.low or 3), int(spec.high or 1000)

    def parse(text: str) -> tuple[int, int]:
        lo, sep, hi = text.partition("..")
        try:
            a, b = int(lo), int(hi)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not A..B") from None
        if not sep or not low <= a <= b <= high:
            raise argparse.ArgumentTypeError(f"{text!r}: need {low} <= A <= B <= {high}")
        return a, b

    return parse


def ratio_range(text: str) -> tuple[float, float]:
    lo, sep, hi = text.partition("..")
    try:
        a, b = float(lo), float(hi)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not LO..HI") from None
    if not sep or not (0 < a <= b) or not math.isfinite(b):
        raise argparse.ArgumentTypeError(f"{text!r}: need 0 < LO <= HI, finite")
    return a, b


def exit_status(prog: str, run: Callable[[], int], refused: tuple[type[Exception], ...]) -> int:
    """``run()``'s exit status, with every error a user can cause said in one
    line on standard error instead of a traceback: bad arguments and
    ``refused`` errors 2, a file that cannot be read or written 2, memory 2,
    a closed pipe (``| head``) 1."""
    try:
        return run()
    except UsageError as exc:
        print(exc, file=sys.stderr)
    except refused as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
    except BrokenPipeError:
        return 1
    except OSError as exc:  # what reaches here is a write: reads raise their own errors
        print(f"{prog}: {exc.filename or ''}: cannot write: {exc.strerror or exc}", file=sys.stderr)
    except MemoryError:
        print(f"{prog}: out of memory (a smaller grid or file would fit)", file=sys.stderr)
    return 2
