"""Design tools: the model's maps (the paper's Fig. 8, 9, 16 and 19) and
sprocket selection over a duty cycle (its "smart tool to select the proper
transmission parameters")."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .geometry import DEFAULT_PITCH_M, chain_length_links, final_drive_ratio
from .model import ChainModel
from .parameters import ChainParams
from .tables import read_columns

FloatArray = npt.NDArray[np.float64]


class DesignError(ValueError):
    """A duty cycle or a request that cannot be used."""


@dataclass(frozen=True)
class Duty:
    """Driving-sprocket speed and torque over time, held between samples."""

    time_s: FloatArray
    speed_rad_s: FloatArray
    torque_Nm: FloatArray

    @property
    def dt_s(self) -> FloatArray:
        """How long each sample holds (the last one: not at all)."""
        return np.diff(self.time_s, append=self.time_s[-1])

    @classmethod
    def from_arrays(cls, time_s: FloatArray, speed: FloatArray, torque: FloatArray, source: str) -> Duty:
        if len(time_s) < 2:
            raise DesignError(f"{source}: a duty cycle needs at least two samples")
        if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(speed)) and np.all(np.isfinite(torque))):
            raise DesignError(f"{source}: the duty cycle has non-finite values")
        if np.any(np.diff(time_s) < 0):
            raise DesignError(f"{source}: time_s must not decrease")
        return cls(time_s, speed, torque)


def held(times: FloatArray, values: FloatArray, at: FloatArray) -> FloatArray:
    """A sampled signal held between samples (zero-order hold), read at ``at``."""
    idx = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 1)
    result: FloatArray = values[idx]
    return result


def read_duty_csv(path: str) -> Duty:
    """A CSV with columns time_s, speed_rad_s, torque_Nm."""
    cols = read_columns(path, ("time_s", "speed_rad_s", "torque_Nm"), error=DesignError)
    return Duty.from_arrays(cols["time_s"], cols["speed_rad_s"], cols["torque_Nm"], path)


def write_duty_csv(duty: Duty, path: str) -> None:
    """The duty cycle in the CSV format :func:`read_duty_csv` reads."""
    with open(path, "w", encoding="utf-8") as f:
        f.write("time_s,speed_rad_s,torque_Nm\n")
        for t, w, c in zip(duty.time_s, duty.speed_rad_s, duty.torque_Nm, strict=True):
            f.write(f"{float(t)!r},{float(w)!r},{float(c)!r}\n")


@dataclass(frozen=True)
class PairResult:
    driving_teeth: int
    driven_teeth: int
    final_drive_ratio: float  # N2 / N1
    mean_efficiency: float  # energy out / energy in
    energy_lost_J: float
    energy_in_J: float
    peak_tight_tension_N: float
    in_envelope: bool  # both teeth counts inside the fitted range
    outside_time_s: float  # duty time outside the fitted envelope


def evaluate_pair(base: ChainParams, driving_teeth: int, driven_teeth: int, duty: Duty) -> PairResult:
    model = pair_model(base, driving_teeth, driven_teeth)
    r = model.evaluate_array(duty.speed_rad_s, duty.torque_Nm)
    dt = duty.dt_s
    e_in = float(np.sum(r.input_power_W * dt))
    e_lost = float(np.sum(r.loss_power_W * dt))
    return PairResult(
        driving_teeth,
        driven_teeth,
        final_drive_ratio(driving_teeth, driven_teeth),
        (e_in - e_lost) / e_in if e_in > 0 else 1.0,
        e_lost,
        e_in,
        float(np.max(r.tight_tension_N)),
        model.static_flags == 0,
        float(np.sum(dt[r.extrapolated])),
    )


def _links_for(n1: int, n2: int) -> int:
    """An even chain length for the rig's centre distance (links only set
    the geometry, not the efficiency)."""
    links = chain_length_links(0.7276, n1, n2, DEFAULT_PITCH_M)
    return 2 * math.ceil(links / 2)


def select_pairs(
    base: ChainParams,
    duty: Duty,
    ratio: tuple[float, float],
    driving: tuple[int, int],
    driven: tuple[int, int],
) -> list[PairResult]:
    """Every pair with a final-drive ratio N2/N1 in ``ratio``, ranked by energy lost."""
    pairs = [
        (n1, n2)
        for n1 in range(driving[0], driving[1] + 1)
        for n2 in range(driven[0], driven[1] + 1)
        if ratio[0] <= n2 / n1 <= ratio[1]
    ]
    if not pairs:
        raise DesignError(
            f"no sprocket pair of {driving[0]}..{driving[1]} x {driven[0]}..{driven[1]} teeth has a final-drive "
            f"ratio N2/N1 in {ratio[0]:g}..{ratio[1]:g} (--driving and --driven widen the teeth)"
        )
    return sorted((evaluate_pair(base, n1, n2, duty) for n1, n2 in pairs), key=lambda p: p.energy_lost_J)


def efficiency_against_teeth(
    base: ChainParams, points: list[tuple[float, float]], driving: range, driven: range
) -> tuple[FloatArray, FloatArray]:
    """Eq. 8 efficiency against N1 (at N2 = N2_0) and against N2 (at
    N1 = N1_0), one row per (speed, torque) point (the paper's Fig. 9)."""
    n1_ref, n2_ref = base.reference_driving_teeth, base.reference_driven_teeth
    by_n1 = np.array(
        [[pair_model(base, n1, n2_ref).fitted_efficiency_array(w, c) for n1 in driving] for w, c in points]
    )
    by_n2 = np.array([[pair_model(base, n1_ref, n2).fitted_efficiency_array(w, c) for n2 in driven] for w, c in points])
    return by_n1, by_n2


def slack_against_speed(base: ChainParams, speeds: FloatArray, driving: range, torque_Nm: float) -> FloatArray:
    """Eq. 12 slack tension against speed, one row per driving sprocket (the
    paper's Fig. 16 and 19)."""
    n2 = base.reference_driven_teeth
    return np.array([pair_model(base, n1, n2).evaluate_array(speeds, torque_Nm).slack_tension_N for n1 in driving])


def pair_model(base: ChainParams, n1: int, n2: int) -> ChainModel:
    """The model of ``base`` on custom n1/n2 sprockets (links for the rig's centres)."""
    return ChainModel(
        base.with_values(
            {"sprocket_set": "", "driving_teeth": n1, "driven_teeth": n2, "chain_links": _links_for(n1, n2)}
        )
    )
