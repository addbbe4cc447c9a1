"""The paper's equations on numpy arrays with nothing else: no guards, no
continuation, no flags.  They hold inside the fitted envelope only (speed
and torque positive, torque at least the envelope's edge, power above the
low-power blend), and there they are the yardstick for
``ChainModel.evaluate_array``: its oracle, written from the paper rather
than from chain_model_py, and the floor of its cost.

Only the constants' values are read from :class:`ChainParams`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from chain_model_py import ChainParams

FloatArray = npt.NDArray[np.float64]


class BareArrays(NamedTuple):
    """The quantities ``ChainArrays`` stores, from the bare equations."""

    efficiency: FloatArray
    tension_efficiency: FloatArray
    slack_tension_N: FloatArray
    wheel_torque_Nm: FloatArray
    input_power_W: FloatArray
    loss_power_W: FloatArray
    driving_loss_power_W: FloatArray


class BareEquations:
    """Eq. 2-12 for one parameter set (equation form, separate teeth coefficients)."""

    def __init__(self, params: ChainParams) -> None:
        n1, n2 = params.driving_teeth, params.driven_teeth
        n1_ref, n2_ref = params.reference_driving_teeth, params.reference_driven_teeth
        e, te, ts = params.efficiency, params.tension_efficiency, params.slack_tension
        # Eq. 8's terms that depend on the teeth alone, percent.
        self.eta_offset = (
            e.c + e.a1 * (2 * math.pi / n1_ref - 2 * math.pi / n1) + e.a2 * (2 * math.pi / n2_ref - 2 * math.pi / n2)
        )
        self.m1, self.m2 = e.m1, e.m2
        self.k1 = te.c01 + te.c1 * n1 + te.c2 * n2  # eq. 10
        self.k2 = te.c02 + te.c3 * n1 + te.c4 * n2  # eq. 10
        self.ts_n = ts.n
        self.ts_a = ts.a / math.sin(math.pi / n1) ** 2  # eq. 12's a / sin^2(pi / N1)
        self.ts_b, self.ts_c = ts.b, ts.c
        self.ts_teeth = n1 - ts.d
        self.tau = n1 / n2  # w_c / w_p
        self.driving_pitch_radius_m = params.pitch_m / (2 * math.sin(math.pi / n1))

    def evaluate(self, w: FloatArray, c: FloatArray) -> BareArrays:
        """The drive at driving-sprocket speeds ``w`` (rad/s) and torques ``c`` (N*m)."""
        eta = (self.eta_offset + self.m1 * c**self.m2 * w) * 0.01  # eq. 8, percent to fraction
        eta_t = self.k1 + self.k2 * eta  # eq. 9, 11
        slack = c**self.ts_n * (self.ts_a * w**2 + self.ts_b * w + self.ts_c) * self.ts_teeth  # eq. 12
        wheel = eta / self.tau * c  # eq. 2
        power = w * c
        loss = power * (1.0 - eta)
        driving_loss = power * (1.0 - eta_t)  # eq. 5: C_Rp w_p
        return BareArrays(eta, eta_t, slack, wheel, power, loss, driving_loss)

    def tight_tension_N(self, bare: BareArrays, c: FloatArray) -> FloatArray:
        """T_t = T_s + eta_T C_p / R_p (eq. 3, 4)."""
        tight: FloatArray = bare.slack_tension_N + bare.tension_efficiency * c / self.driving_pitch_radius_m
        return tight

    def driven_loss_power_W(self, bare: BareArrays) -> FloatArray:
        """C_Rc w_c = (C_p / tau)(eta_T - eta) tau w_p (eq. 6)."""
        driven: FloatArray = bare.input_power_W * (bare.tension_efficiency - bare.efficiency)
        return driven


def physical_points(
    bare: BareEquations, params: ChainParams, n: int, rng: np.random.Generator, torque_max_Nm: float = 400.0
) -> tuple[FloatArray, FloatArray]:
    """``n`` operating points drawn uniformly inside the fitted envelope
    (speed 0 to its maximum, torque from its edge to ``torque_max_Nm``)
    where the bare equations are physical, so no safeguard of the model
    acts: power above the low-power blend, eta within the efficiency
    limits and eta <= eta_T <= 1."""
    e, c = params.envelope, params.continuation
    speeds: list[FloatArray] = []
    torques: list[FloatArray] = []
    found = 0
    while found < n:
        w = rng.uniform(0.0, e.speed_max, n)
        t = rng.uniform(e.torque_min, torque_max_Nm, n)
        r = bare.evaluate(w, t)
        eta, eta_t = r.efficiency, r.tension_efficiency
        keep = (
            (r.input_power_W >= c.power_threshold)
            & (eta >= c.efficiency_min)
            & (eta <= c.efficiency_max)
            & (eta <= eta_t)
            & (eta_t <= 1.0)
        )
        speeds.append(w[keep])
        torques.append(t[keep])
        found += int(keep.sum())
    return np.concatenate(speeds)[:n], np.concatenate(torques)[:n]
