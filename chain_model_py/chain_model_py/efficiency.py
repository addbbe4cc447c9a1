"""System efficiency eta (eq. 8) and chain tension efficiency eta_T (eq. 9-11).

These are the paper's bare equations.  They hold inside the fitted envelope
only; :mod:`chain_model_py.model` decides where they are evaluated and how
the drive behaves outside it.  Every function works on floats and on numpy
arrays alike.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np
import numpy.typing as npt

Number = TypeVar("Number", float, npt.NDArray[np.float64])


def teeth_angle_difference_rad(reference_teeth: float, teeth: Number) -> Number:
    """2 pi / N0 - 2 pi / N, rad: the change of the pitch-polygon angle (eq. 7)
    from the reference sprocket, the regressor of eq. 8's teeth terms."""
    return 2.0 * math.pi / reference_teeth - 2.0 * math.pi / teeth


def efficiency_offset_percent(
    c: float,
    a1: float,
    a2: float,
    driving_teeth: Number,
    driven_teeth: Number,
    reference_driving_teeth: float = 16.0,
    reference_driven_teeth: float = 40.0,
) -> Number:
    """The speed- and torque-independent part of eq. 8, percent.

    c + a1 (2 pi/N1_0 - 2 pi/N1) + a2 (2 pi/N2_0 - 2 pi/N2)  (eq. 8)
    """
    return (
        c
        + a1 * teeth_angle_difference_rad(reference_driving_teeth, driving_teeth)
        + a2 * teeth_angle_difference_rad(reference_driven_teeth, driven_teeth)
    )


def efficiency_percent(
    offset_percent: float | npt.NDArray[np.float64], m1: float, m2: float, torque_Nm: Number, speed_rad_s: Number
) -> Number:
    """System efficiency eta in percent (eq. 8).

    eta = c + m1 C_p^m2 w_p + teeth terms, with the teeth terms already in
    ``offset_percent`` (:func:`efficiency_offset_percent`).  ``torque_Nm``
    must be positive: C_p^m2 is infinite at zero for m2 < 0.
    """
    eta: Number = offset_percent + m1 * torque_Nm**m2 * speed_rad_s  # eq. 8
    return eta


def tension_efficiency_coefficients(
    c01: float,
    c1: float,
    c2: float,
    c02: float,
    c3: float,
    c4: float,
    driving_teeth: float,
    driven_teeth: float,
) -> tuple[float, float]:
    """k1 and k2 of eq. 9 from the teeth counts (eq. 10).

    k1 = c01 + c1 N1 + c2 N2, k2 = c02 + c3 N1 + c4 N2.
    """
    k1 = c01 + c1 * driving_teeth + c2 * driven_teeth  # eq. 10
    k2 = c02 + c3 * driving_teeth + c4 * driven_teeth  # eq. 10
    return k1, k2


def reduced_tension_efficiency_coefficients(
    c01: float, c1: float, c2: float, driving_teeth: float, driven_teeth: float
) -> tuple[float, float]:
    """k1 and k2 of the paper's three-constant form, k1 + k2 = 1 (section 4.2).

    The paper finds c02 ~ 1 - c01, c3 ~ -c1, c4 ~ -c2; imposing them exactly
    gives k1 = c01 + c1 N1 + c2 N2 and k2 = 1 - k1.
    """
    k1 = c01 + c1 * driving_teeth + c2 * driven_teeth  # eq. 10 with k1 + k2 = 1
    return k1, 1.0 - k1


def tension_efficiency(k1: float, k2: float, efficiency: Number) -> Number:
    """Chain tension efficiency eta_T = k1 + k2 eta, fractions (eq. 9, 11)."""
    return k1 + k2 * efficiency  # eq. 9


def tension_loss(k1: float, k2: float, efficiency: Number) -> Number:
    """1 - eta_T = (1 - k1) - k2 eta (eq. 9): the driving sprocket's share of
    the input power lost (eq. 5)."""
    return (1.0 - k1) - k2 * efficiency  # eq. 9
