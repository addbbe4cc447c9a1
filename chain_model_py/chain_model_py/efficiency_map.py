"""Map-based system efficiency (the paper's conclusions, first point).

Given a measured or simulated efficiency map of the reference pair over a
speed x torque grid, eq. 8's speed-torque term is not needed: the teeth
terms of eq. 8 shift the map to other sprockets.  The map is interpolated
bilinearly and held at its edges outside the grid.

File format (CSV, ``#`` starts a comment)::

    speed_rad_s,20,50,100,150      <- header: torques in N*m
    100,0.9752,0.9786,0.9800,...   <- speed in rad/s, then efficiency (fraction)
"""

from __future__ import annotations

import bisect
import csv
import io
import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .messages import brief
from .textfile import TextFileError, read_text


class EfficiencyMapError(ValueError):
    """The map file is missing or malformed."""


@dataclass(frozen=True)
class EfficiencyMap:
    """Efficiency of the reference pair on a rectangular grid (fractions)."""

    speeds_rad_s: tuple[float, ...]
    torques_Nm: tuple[float, ...]
    efficiency: tuple[tuple[float, ...], ...]  # [speed index][torque index]

    def __post_init__(self) -> None:
        for name, axis in (("speed", self.speeds_rad_s), ("torque", self.torques_Nm)):
            if len(axis) < 2:
                raise EfficiencyMapError(f"the map needs at least two {name} values")
            if any(not math.isfinite(x) for x in axis) or any(b <= a for a, b in itertools.pairwise(axis)):
                raise EfficiencyMapError(f"the map's {name} values must be finite and strictly increasing")
        if len(self.efficiency) != len(self.speeds_rad_s) or any(
            len(row) != len(self.torques_Nm) for row in self.efficiency
        ):
            raise EfficiencyMapError("the map's rows must have one efficiency per torque")
        if any(not (0.0 < e <= 1.0) for row in self.efficiency for e in row):
            raise EfficiencyMapError("map efficiencies must be fractions in (0, 1]")
        object.__setattr__(self, "_grid", np.array(self.efficiency, dtype=np.float64))
        object.__setattr__(self, "_speeds", np.array(self.speeds_rad_s))
        object.__setattr__(self, "_torques", np.array(self.torques_Nm))

    @classmethod
    def from_csv(cls, path: str) -> EfficiencyMap:
        """Read a map file; EfficiencyMapError names the file and the line."""
        try:
            text = read_text(path, "efficiency map")
            reader = csv.reader(io.StringIO(text, newline=""))
            rows = [(i, r) for i, r in enumerate(reader, 1) if r and not r[0].lstrip().startswith("#")]
        except TextFileError as exc:
            raise EfficiencyMapError(str(exc)) from None
        except csv.Error as exc:
            raise EfficiencyMapError(f"{path}: line {reader.line_num}: not a CSV table: {exc}") from None
        if len(rows) < 3:
            raise EfficiencyMapError(f"{path}: an efficiency map needs a header and at least two rows")

        def numbers(line: int, cells: list[str]) -> list[float]:
            try:
                return [float(c) for c in cells]
            except ValueError:
                raise EfficiencyMapError(f"{path}: line {line}: expected numbers, got {brief(cells)}") from None

        header_line, header = rows[0]
        torques = numbers(header_line, header[1:])
        speeds: list[float] = []
        grid: list[tuple[float, ...]] = []
        for line, cells in rows[1:]:
            values = numbers(line, cells)
            if len(values) != len(torques) + 1:
                raise EfficiencyMapError(
                    f"{path}: line {line}: expected a speed and {len(torques)} efficiencies, got {len(values)} cells"
                )
            speeds.append(values[0])
            grid.append(tuple(values[1:]))
        try:
            return cls(tuple(speeds), tuple(torques), tuple(grid))
        except EfficiencyMapError as exc:
            raise EfficiencyMapError(f"{path}: {exc}") from None

    def to_csv(self, path: str, comment: str = "") -> None:
        """Write the map in the format :meth:`from_csv` reads."""
        with open(path, "w", encoding="utf-8", newline="") as f:
            for line in comment.splitlines():
                f.write(f"# {line}\n")
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(["speed_rad_s", *(f"{t:g}" for t in self.torques_Nm)])
            for speed, row in zip(self.speeds_rad_s, self.efficiency, strict=True):
                writer.writerow([f"{speed:g}", *(f"{e:.9f}" for e in row)])

    def contains(self, speed_rad_s: float, torque_Nm: float) -> bool:
        """Whether the point lies on the grid (not held at an edge)."""
        s, t = self.speeds_rad_s, self.torques_Nm
        return s[0] <= speed_rad_s <= s[-1] and t[0] <= torque_Nm <= t[-1]

    def efficiency_at(self, speed_rad_s: float, torque_Nm: float) -> float:
        """Bilinear interpolation of the map at one point, fraction."""
        i, u = _cell(self.speeds_rad_s, speed_rad_s)
        j, v = _cell(self.torques_Nm, torque_Nm)
        e = self.efficiency
        low = e[i][j] + (e[i][j + 1] - e[i][j]) * v
        high = e[i + 1][j] + (e[i + 1][j + 1] - e[i + 1][j]) * v
        return low + (high - low) * u

    def efficiency_array(
        self, speed_rad_s: npt.NDArray[np.float64], torque_Nm: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """Bilinear interpolation of the map on arrays, fraction."""
        i, u = _cells(self._speeds, speed_rad_s)  # type: ignore[attr-defined]
        j, v = _cells(self._torques, torque_Nm)  # type: ignore[attr-defined]
        g = self._grid  # type: ignore[attr-defined]
        low = g[i, j] + (g[i, j + 1] - g[i, j]) * v
        high = g[i + 1, j] + (g[i + 1, j + 1] - g[i + 1, j]) * v
        result: npt.NDArray[np.float64] = low + (high - low) * u
        return result

    def inside_array(
        self, speed_rad_s: npt.NDArray[np.float64], torque_Nm: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.bool_]:
        s, t = self.speeds_rad_s, self.torques_Nm
        inside: npt.NDArray[np.bool_] = (
            (speed_rad_s >= s[0]) & (speed_rad_s <= s[-1]) & (torque_Nm >= t[0]) & (torque_Nm <= t[-1])
        )
        return inside


def _cell(axis: tuple[float, ...], x: float) -> tuple[int, float]:
    """Index of the grid cell holding x and x's position in it, held at the ends."""
    if x <= axis[0]:
        return 0, 0.0
    if x >= axis[-1]:
        return len(axis) - 2, 1.0
    i = bisect.bisect_right(axis, x) - 1
    return i, (x - axis[i]) / (axis[i + 1] - axis[i])


def _cells(
    axis: npt.NDArray[np.float64], x: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.float64]]:
    xc = np.clip(x, axis[0], axis[-1])
    i = np.clip(np.searchsorted(axis, xc, side="right") - 1, 0, len(axis) - 2)
    u = (xc - axis[i]) / (axis[i + 1] - axis[i])
    return i, u
