"""Eq. 8, 11, 12 and 3 written out from the paper, independently of
chain_model_py: the oracle the tests hold the package's formulas to."""

from __future__ import annotations

import math

PITCH_M = 0.015875  # 5/8 in, the paper's chain

# Tables 1-3 of the paper; Table 3's c is "tc" here, apart from Table 1's c.
PAPER = {
    "c": 98.687,
    "m1": -0.37372,
    "m2": -0.90772,
    "a1": 4.7222,
    "a2": 5.4665,
    "c01": 0.1623,
    "c1": 0.01772,
    "c2": -0.003692,
    "c02": 0.8429,
    "c3": -0.01835,
    "c4": 0.003707,
    "n": -0.05334,
    "a": -6.304e-7,
    "b": 7.267e-5,
    "tc": -0.3734,
    "d": 144.1,
}


def equations(k: dict[str, float], n1: float, n2: float, w: float, c: float) -> tuple[float, float, float, float]:
    """eta (eq. 8), eta_T (eq. 11), T_s in N (eq. 12) and T_t in N (eq. 3)
    for teeth n1/n2, speed w in rad/s and torque c in N*m."""
    eta = (
        k["c"]
        + k["m1"] * c ** k["m2"] * w
        + k["a1"] * (2 * math.pi / 16 - 2 * math.pi / n1)
        + k["a2"] * (2 * math.pi / 40 - 2 * math.pi / n2)
    ) / 100
    eta_t = (k["c01"] + k["c1"] * n1 + k["c2"] * n2) + (k["c02"] + k["c3"] * n1 + k["c4"] * n2) * eta
    ts = c ** k["n"] * (k["a"] * w**2 / math.sin(math.pi / n1) ** 2 + k["b"] * w + k["tc"]) * (n1 - k["d"])
    tt = ts + eta_t * c / (PITCH_M / (2 * math.sin(math.pi / n1)))
    return eta, eta_t, ts, tt
