"""Values as they appear in one-line error messages."""

from __future__ import annotations

import reprlib
from typing import Any

_REPR = reprlib.Repr()
_REPR.maxlevel = 2
_REPR.maxlist = _REPR.maxtuple = _REPR.maxarray = 6
_REPR.maxdict = 4
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlong = 40


def brief(value: Any) -> str:
    """``repr(value)`` cut to a few dozen characters: a client may send a
    100 MB string or a nested structure that would take forever to print."""
    return _REPR.repr(value)
