"""Whether the chain at a swingarm pose is one the model holds for: an
error when it is taut or over-taut (no slack span to sag), a warning when
its clearance leaves the band the fit is taken to hold in (docs/geometry.md,
"The swingarm in the node")."""

from __future__ import annotations

from typing import Literal, NamedTuple

from .parameters import Swingarm
from .swingarm import SwingarmPose


class Verdict(NamedTuple):
    """What is wrong with a pose, and how badly."""

    level: Literal["error", "warning"]
    message: str


def pose_verdict(pose: SwingarmPose, swingarm: Swingarm) -> Verdict | None:
    """The verdict on ``pose`` under ``swingarm``'s clearance band
    (clearance_min to clearance_max, m), or None when the chain has slack
    and its clearance 2 h is inside the band."""
    if pose.taut:
        return Verdict(
            "error",
            f"chain {'over-taut' if pose.extra_length_m < 0.0 else 'taut'} at swingarm angle "
            f"{pose.swingarm_angle_rad:.6g} rad: {-pose.extra_length_m * 1000:.3g} mm short of the "
            f"{pose.center_distance_m * 1000:.2f} mm centre distance",
        )
    if not swingarm.clearance_min <= pose.clearance_m <= swingarm.clearance_max:
        return Verdict(
            "warning",
            f"clearance {pose.clearance_m * 1000:.3g} mm outside the clearance the fit assumes "
            f"({swingarm.clearance_min * 1000:g} to {swingarm.clearance_max * 1000:g} mm)",
        )
    return None
