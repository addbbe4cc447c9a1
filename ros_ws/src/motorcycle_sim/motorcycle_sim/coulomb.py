"""Coulomb friction's direction, for the clutch and the tyre alike."""

from __future__ import annotations


def sign(x: float) -> float:
    """+1, -1 or 0: the direction of a slip (or of the torque that would
    start one), which the friction opposes."""
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0
