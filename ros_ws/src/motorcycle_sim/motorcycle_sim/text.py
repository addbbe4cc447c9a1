"""How engine_sim and vehicle_sim write numbers and inputs into diagnostics."""

from __future__ import annotations


def fmt(value: float) -> str:
    """A value to nine significant digits."""
    return f"{value:.9g}"


def awaited_coupling(coupling: tuple[str, str]) -> str:
    """The chain's torque, named by both its topics, while none has come:
    the model steps on 0 meanwhile."""
    return f"{coupling[0]} or {coupling[1]} (stepping with 0)"
