"""Span tensions: ideal tension (eq. 4), slack span (eq. 12), tight span (eq. 3).

Bare equations, valid inside the fitted envelope; they work on floats and
numpy arrays alike.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .efficiency import Number


def ideal_tension_N(torque_Nm: Number, driving_pitch_radius_m: float) -> Number:
    """Tight-span tension of a lossless drive with no slack tension, N (eq. 4).

    T_ideal = C_p / R_p.
    """
    return torque_Nm / driving_pitch_radius_m  # eq. 4


def slack_speed_coefficient(a: float, driving_teeth: Number) -> Number:
    """a / sin^2(pi / N1) of eq. 12, N^(1-n) m^-n / (rad/s)^2.

    The centrifugal term of eq. 12 grows with the square of the chain's
    peripheral speed R_p w_p, hence the 1 / sin^2(pi / N1).
    """
    return a / np.sin(math.pi / driving_teeth) ** 2  # type: ignore[no-any-return]


def slack_tension_N(
    torque_Nm: Number,
    speed_rad_s: Number,
    n: float,
    speed_coefficient: float | npt.NDArray[np.float64],
    b: float,
    c: float,
    teeth_factor: float | npt.NDArray[np.float64],
) -> Number:
    """Slack-span tension T_s, N (eq. 12).

    T_s = C_p^n (a w_p^2 / sin^2(pi/N1) + b w_p + c) (N1 - d), with
    ``speed_coefficient`` = a / sin^2(pi/N1) (:func:`slack_speed_coefficient`)
    and ``teeth_factor`` = N1 - d.  ``torque_Nm`` must be positive.
    """
    slack: Number = torque_Nm**n * ((speed_coefficient * speed_rad_s + b) * speed_rad_s + c) * teeth_factor  # eq. 12
    return slack


def tight_tension_N(slack_N: Number, tension_efficiency: Number, ideal_N: Number) -> Number:
    """Tight-span tension T_t = T_s + eta_T T_ideal, N (eq. 3 solved for T_t)."""
    return slack_N + tension_efficiency * ideal_N  # eq. 3
