"""The continuation outside the fitted envelope, written once: rules 2-8 of
docs/model.md ("Outside the fitted envelope") for floats and for numpy
arrays alike.

Each rule takes an ``ops`` argument, :data:`SCALAR` or :data:`ARRAY`, for
the few steps that cannot be written with operators alone: a floor, a
clamp, a quotient taken only where back-driven.  On floats these are plain ``if``
statements, which keeps the single operating point cheap; on arrays they
are numpy calls on whole blocks.  The floors, clamps and the blend add the
flag bit of the rule that acted to the ``flags`` they are given, so a
result says why it was extrapolated or limited.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Final, TypeAlias

import numpy as np
import numpy.typing as npt

from .efficiency import tension_loss

FloatArray = npt.NDArray[np.float64]

# Flags: why a result is extrapolated (outside the fitted envelope) ...
DRIVING_TEETH_OUTSIDE = 1 << 0
DRIVEN_TEETH_OUTSIDE = 1 << 1
TORQUE_BELOW_ENVELOPE = 1 << 2
SPEED_ABOVE_ENVELOPE = 1 << 3
REVERSE = 1 << 4
BACK_DRIVEN = 1 << 5
MAP_EDGE = 1 << 6
# ... or limited (the continuation changed what the equations give).
SLACK_TORQUE_FLOOR = 1 << 7
EFFICIENCY_CEILING = 1 << 8
EFFICIENCY_FLOOR = 1 << 9
LOSS_SHARE_LIMITED = 1 << 10
LOW_POWER_BLEND = 1 << 11

EXTRAPOLATED_MASK = (1 << 7) - 1
LIMITED_MASK = ((1 << 12) - 1) & ~EXTRAPOLATED_MASK


class ScalarOps:
    """The rules' branching steps on Python floats.  ``flags`` is an int;
    the bit is added only when the step acts, the rare case."""

    def floor(self, x: float, lo: float, flags: int, bit: int) -> tuple[float, int]:
        """max(x, lo), and ``bit`` added to ``flags`` if x was below ``lo``."""
        if x < lo:
            return lo, flags | bit
        return x, flags

    def clamp(self, x: float, lo: float, hi: float, flags: int, below_bit: int, above_bit: int) -> tuple[float, int]:
        """x limited to [lo, hi], and the bit of the side it crossed added to ``flags``."""
        if x > hi:
            return hi, flags | above_bit
        if x < lo:
            return lo, flags | below_bit
        return x, flags

    def invert_where(self, mask: bool, x: float, d: float) -> tuple[float, float]:
        """(x / d, 1 / d) where ``mask`` holds, else (x, d): one step, since
        a call costs more than the arithmetic."""
        if mask:
            return x / d, 1.0 / d
        return x, d

    def scale_where(
        self, mask: bool, x: float, factor: Callable[[float], float], at: float, scale: float, flags: int, bit: int
    ) -> tuple[float, int]:
        """x * factor(at * scale) where ``mask`` holds, else x; ``bit`` added
        to ``flags`` where it holds."""
        if mask:
            return x * factor(at * scale), flags | bit
        return x, flags


U16Array = npt.NDArray[np.uint16]
BoolArray = npt.NDArray[np.bool_]


class ArrayOps:
    """The rules' branching steps on float64 arrays, ``flags`` a uint16
    array updated in place.  Masks blend as 0/1 factors instead of
    np.where, which is several times slower when the mask changes from
    point to point.

    Inside the fitted envelope no step acts, so each first asks, with a
    reduction or two over the (never empty) block, whether it acts
    anywhere, and if not returns its input itself, as the float steps do:
    the full step would give the same numbers and add no flag.  NaN fails
    the test and takes the full step.
    """

    def floor(self, x: FloatArray, lo: float, flags: U16Array, bit: int) -> tuple[FloatArray, U16Array]:
        if x.min() >= lo:
            return x, flags
        flags |= (x < lo) * np.uint16(bit)
        return np.maximum(x, lo), flags

    def clamp(
        self, x: FloatArray, lo: float, hi: float, flags: U16Array, below_bit: int, above_bit: int
    ) -> tuple[FloatArray, U16Array]:
        if x.min() >= lo and x.max() <= hi:
            return x, flags
        value = np.clip(x, lo, hi)
        if below_bit == above_bit:
            flags |= (value != x) * np.uint16(above_bit)
        else:
            flags |= (x > hi) * np.uint16(above_bit)
            flags |= (x < lo) * np.uint16(below_bit)
        return value, flags

    def invert_where(self, mask: BoolArray, x: FloatArray, d: FloatArray) -> tuple[FloatArray, FloatArray]:
        if not mask.any():
            return x, d
        # Both as quotients: (x / d, 1 / d) where masked, (x / 1, d / 1)
        # elsewhere, the float step's divisions bit for bit.  The blends
        # 1 + (d - 1) and d + (1 - d) are exactly d and 1 for d in [0.5, 2]
        # (Sterbenz), which the efficiency floor's default keeps d in.
        masked = mask.astype(np.float64)
        divisor = 1.0 + masked * (d - 1.0)
        return x / divisor, (d + masked * (1.0 - d)) / divisor

    def scale_where(
        self,
        mask: BoolArray,
        x: FloatArray,
        factor: Callable[[FloatArray], FloatArray],
        at: FloatArray,
        scale: float,
        flags: U16Array,
        bit: int,
    ) -> tuple[FloatArray, U16Array]:
        if not mask.any():
            return x, flags
        # In place on the masked points alone: they are few, and whole-array
        # passes would cost more than the indexing.
        where = np.flatnonzero(mask)
        x[where] *= factor(at[where] * scale)
        flags |= mask * np.uint16(bit)
        return x, flags


SCALAR: Final = ScalarOps()
ARRAY: Final = ArrayOps()

# The rules' quantities are typed Any: floats with ScalarOps, float64 arrays with ArrayOps.
Ops: TypeAlias = ScalarOps | ArrayOps


def held_torque(ops: Ops, torque_Nm: Any, torque_min_Nm: float, flags: Any) -> tuple[Any, Any]:
    """Rule 2: the torque eq. 8 is evaluated at, N*m: no less than the
    envelope's edge, where the bare equation still holds; (torque, flags)."""
    return ops.floor(torque_Nm, torque_min_Nm, flags, TORQUE_BELOW_ENVELOPE)


def limited_efficiency(
    ops: Ops, bare: Any, efficiency_min: float, efficiency_max: float, flags: Any
) -> tuple[Any, Any]:
    """Rule 3: eq. 8's efficiency as a fraction kept in [efficiency_min,
    efficiency_max]; (efficiency, flags)."""
    return ops.clamp(bare, efficiency_min, efficiency_max, flags, EFFICIENCY_FLOOR, EFFICIENCY_CEILING)


def loss_share(ops: Ops, k1: float, k2: float, efficiency: Any, loss_fraction: Any, flags: Any) -> tuple[Any, Any]:
    """Rule 4: the driving sprocket's share of the loss, (1 - eta_T) / (1 - eta)
    (eq. 9), kept in [0, 1] so that neither sprocket gains energy; (share, flags)."""
    share = tension_loss(k1, k2, efficiency) / loss_fraction
    return ops.clamp(share, 0.0, 1.0, flags, LOSS_SHARE_LIMITED, LOSS_SHARE_LIMITED)


def smoothstep(x: Any) -> Any:
    """3x^2 - 2x^3: 0 at 0 and 1 at 1, with zero slope at both ends."""
    return x * x * (3.0 - 2.0 * x)


def low_power_blend(
    ops: Ops, loss_fraction: Any, power_magnitude_W: Any, threshold_W: float, inv_threshold_W: float, flags: Any
) -> tuple[Any, Any]:
    """Rule 5: below ``threshold_W`` of transmitted power the loss fraction
    goes to zero with a smoothstep of |P| / P0, so the drive is lossless and
    smooth at standstill; (loss fraction, flags).  Arrays change in place."""
    blended = power_magnitude_W < threshold_W
    return ops.scale_where(
        blended, loss_fraction, smoothstep, power_magnitude_W, inv_threshold_W, flags, LOW_POWER_BLEND
    )


def power_direction(
    ops: Ops, power_W: Any, power_magnitude_W: Any, loss_fraction: Any, transmitted: Any, share: Any
) -> tuple[Any, Any, Any, Any, Any]:
    """Rules 6 and 7, in one function: the scalar step cannot afford a call more.

    Rule 6, power direction: when the wheel drives (power_W < 0), LossyGear's
    rule, the efficiency applies on the engine side, so the loss per unit
    input power is (1 - eta) / eta and the wheel torque is C_p / (eta tau).
    Rule 7, loss split: the sprockets share the loss (1 - eta_T) : (eta_T - eta)
    (eq. 5, 6).

    Returns (wheel torque over its lossless value, eta_T of eq. 3, the loss
    W, the driving sprocket's part of it W, back-driven).
    """
    back_driven = power_W < 0.0
    loss_per_input, torque_factor = ops.invert_where(back_driven, loss_fraction, transmitted)
    # Back-driven the tight span carries more than the ideal tension.  The
    # sign 2b - 1 is +1 or -1 exactly, so eta_T is 1 +- share * loss bit for
    # bit as a branch would give it.
    tension_efficiency = 1.0 + (2.0 * back_driven - 1.0) * (share * loss_per_input)
    lost = power_magnitude_W * loss_per_input
    return torque_factor, tension_efficiency, lost, share * lost, back_driven


def slack_torque(ops: Ops, torque_Nm: Any, floor_Nm: float, flags: Any) -> tuple[Any, Any]:
    """Rule 8: the torque eq. 12 is evaluated at, N*m: no less than the
    floor, where C_p^n stays finite and positive; (torque, flags)."""
    return ops.floor(torque_Nm, floor_Nm, flags, SLACK_TORQUE_FLOOR)
