"""Fit the model's constants to data (the paper's method, section 4 and
conclusions): eq. 8 to measured efficiency, eq. 11 to the tension
efficiency (eq. 3) where both span tensions are measured, eq. 12 to the
slack tension; and the few-tests mode, a1 and a2 on top of a given map.

scipy is imported here only: the model itself does not need it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from .efficiency import efficiency_offset_percent, efficiency_percent, teeth_angle_difference_rad
from .geometry import pitch_radius_m
from .parameters import ChainParams
from .specs import PARAMETER_SPECS
from .tables import read_columns
from .tension import slack_speed_coefficient, slack_tension_N

FloatArray = npt.NDArray[np.float64]
REQUIRED = ("speed_rad_s", "torque_Nm", "driving_teeth", "driven_teeth", "efficiency")
OPTIONAL = ("slack_tension_N", "tight_tension_N")
EFFICIENCY_KEYS = ("c", "m1", "m2", "a1", "a2")
TENSION_EFFICIENCY_KEYS = ("c01", "c1", "c2", "c02", "c3", "c4")
SLACK_KEYS = ("n", "a", "b", "c", "d")


# What each constant multiplies, the data column that must vary for it to be
# fitted (None: none need), and the data that would pin it down.
ROLES: dict[str, tuple[str, str | None, str]] = {
    "efficiency.c": ("the constant term", None, "add points, or measure with less noise"),
    "efficiency.m1": ("the speed term C_p^m2 w_p", "speed", "add points at other speeds"),
    "efficiency.m2": ("the torque exponent", "torque", "add points at other torques"),
    "efficiency.a1": ("the driving-teeth term", "n1", "add points with other driving teeth"),
    "efficiency.a2": ("the driven-teeth term", "n2", "add points with other driven teeth"),
    "slack_tension.n": ("the torque exponent", "torque", "add points at other torques"),
    "slack_tension.a": ("the speed-squared term", "speed", "add points at other speeds"),
    "slack_tension.b": ("the speed term", "speed", "add points at other speeds"),
    "slack_tension.c": ("the term at rest", None, "add points at low speed"),
    "slack_tension.d": ("the driving-teeth factor (N1 - d)", "n1", "add points with other driving teeth"),
    "tension_efficiency.c01": (
        "the constant term of k1",
        None,
        "add points, or measure the span tensions with less noise",
    ),
    "tension_efficiency.c1": ("N1 in k1", "n1", "add points with other driving teeth"),
    "tension_efficiency.c2": ("N2 in k1", "n2", "add points with other driven teeth"),
    "tension_efficiency.c02": (
        "the efficiency in k2",
        "efficiency",
        "add points of other efficiency, or measure the span tensions with less noise",
    ),
    "tension_efficiency.c3": ("N1 in k2", "n1", "add points with other driving teeth"),
    "tension_efficiency.c4": ("N2 in k2", "n2", "add points with other driven teeth"),
}
COLUMN_NAMES = {
    "speed": "speed",
    "torque": "torque",
    "n1": "driving teeth",
    "n2": "driven teeth",
    "efficiency": "efficiency",
}
UNDETERMINED_RELATIVE_ERROR = 0.5
"""A constant whose standard error is at least this share of its value is
not determined by the data: its sign is within two sigma of chance."""


def determination_notes(result: FitResult, data: Data) -> dict[str, str]:
    """For each fitted constant the data leave undetermined, why and what
    data would pin it down: the data do not vary what it multiplies, or
    its standard error is comparable to or larger than its value."""
    notes: dict[str, str] = {}
    for name, value in result.values.items():
        if not isinstance(value, float) or name not in ROLES:
            continue
        role, column, remedy = ROLES[name]
        if name in result.kept:
            notes[name] = f"{name} kept: the data do not vary the {COLUMN_NAMES[column or '']} ({role})"
            continue
        if column is not None and np.ptp(getattr(data, column)) == 0:
            notes[name] = (
                f"{name} undetermined: it multiplies {role}, and the data do not vary the {COLUMN_NAMES[column]}: "
                f"{remedy}"
            )
            continue
        error = result.standard_errors.get(name)
        if error is not None and error >= UNDETERMINED_RELATIVE_ERROR * abs(value):
            notes[name] = (
                f"{name} undetermined: its standard error {error:.3g} is comparable to its value {value:.3g}; "
                f"it multiplies {role}: {remedy}"
            )
    return notes


class CalibrationError(ValueError):
    """Data that cannot be fitted, or a fit that failed."""


@dataclass
class Data:
    speed: FloatArray
    torque: FloatArray
    n1: FloatArray
    n2: FloatArray
    efficiency: FloatArray
    slack: FloatArray | None = None
    tight: FloatArray | None = None

    def __len__(self) -> int:
        return len(self.speed)


def read_data(path: str) -> Data:
    """Rows of a CSV file with the columns of REQUIRED (and OPTIONAL)."""
    arr = read_columns(path, REQUIRED, OPTIONAL, CalibrationError)
    data = Data(
        arr["speed_rad_s"],
        arr["torque_Nm"],
        arr["driving_teeth"],
        arr["driven_teeth"],
        arr["efficiency"],
        arr.get("slack_tension_N"),
        arr.get("tight_tension_N"),
    )
    if len(data) == 0:
        raise CalibrationError(f"{path}: no data rows")
    if np.any(data.torque <= 0) or np.any(data.speed < 0):
        raise CalibrationError(f"{path}: the fit needs driving points (torque > 0, speed >= 0)")
    if np.any((data.efficiency <= 0) | (data.efficiency > 1)):
        raise CalibrationError(f"{path}: efficiency must be a fraction in (0, 1]")
    return data


@dataclass
class FitResult:
    values: dict[str, float | str]
    report: list[str] = field(default_factory=list)
    standard_errors: dict[str, float] = field(default_factory=dict)
    """One-sigma uncertainty of each fitted constant, from the residuals and
    the Jacobian at the solution: sigma^2 (J^T J)^-1."""
    kept: frozenset[str] = frozenset()
    """Constants held at their start value, since the data cannot fit them."""


def _standard_errors(jacobian: FloatArray, residuals: FloatArray, keys: list[str]) -> dict[str, float]:
    dof = max(len(residuals) - len(keys), 1)
    sigma2 = float(residuals @ residuals) / dof
    # Columns scaled to unit norm first: the constants differ by ten orders
    # of magnitude, and unscaled, pinv would drop the direction of a
    # trade-off (eq. 12's scale against d) as rounding, hiding its error.
    scale = np.linalg.norm(jacobian, axis=0)
    scale[scale == 0.0] = 1.0
    scaled = jacobian / scale
    try:
        cov = np.linalg.pinv(scaled.T @ scaled) * sigma2 / np.outer(scale, scale)
    except np.linalg.LinAlgError:
        return {}
    return {k: float(math.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(keys)}


def _errors(name: str, model: FloatArray, measured: FloatArray) -> str:
    pct = 100 * np.abs(model - measured) / np.abs(measured)
    return f"{name}: max error {pct.max():.3f} %, mean {pct.mean():.3f} % over {len(measured)} points"


def _solve(
    residual: object, x0: list[float], lower: list[float], upper: list[float], what: str, n: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Bounded least squares: the solution, its Jacobian and residuals."""
    if n <= len(x0):
        raise CalibrationError(f"{what}: {n} points are too few for {len(x0)} constants (need at least {len(x0) + 1})")
    result = least_squares(
        residual, np.array(x0), bounds=(lower, upper), x_scale="jac", max_nfev=20000, ftol=1e-12, xtol=1e-12, gtol=1e-12
    )
    if not result.success or not np.all(np.isfinite(result.x)):
        raise CalibrationError(f"{what}: the fit did not converge ({result.message})")
    return np.asarray(result.x, dtype=np.float64), np.asarray(result.jac), np.asarray(result.fun)


def _bounds(group: str, keys: tuple[str, ...]) -> tuple[list[float], list[float]]:
    """The spec table's range of each constant, as least-squares bounds."""
    specs = [PARAMETER_SPECS[f"{group}.{k}"] for k in keys]
    return [float(s.low) for s in specs if s.low is not None], [float(s.high) for s in specs if s.high is not None]


def fit(data: Data, base: ChainParams, reduced: bool = False) -> FitResult:
    """Least-squares fits of eq. 8, eq. 11 and eq. 12, starting from the
    paper's constants and bounded by the spec table's ranges (m2 < 1;
    -1 < n < 0; k1 about 0.1-0.3 and k2 about 0.7-0.9 are checked)."""
    result = _fit_efficiency(data, base)
    if data.slack is None:
        result.report.append("slack and tight tension: no columns, eq. 11 and eq. 12 constants kept")
        return result
    _fit_slack_tension(data, data.slack, base, result)
    if data.tight is not None:
        r_p = np.array([pitch_radius_m(n, base.pitch_m) for n in data.n1])
        eta_t = (data.tight - data.slack) / (data.torque / r_p)  # eq. 3 and 4
        fitted, te_errors = _fit_tension_efficiency(data, eta_t, reduced, result.report)
        result.values.update(fitted)
        result.standard_errors.update(te_errors)
        result.values["model.tension_efficiency_form"] = "reduced" if reduced else "full"
    return result


def _fit_efficiency(data: Data, base: ChainParams) -> FitResult:
    """Eq. 8 to the measured efficiency."""
    n1_ref, n2_ref = base.reference_driving_teeth, base.reference_driven_teeth
    eta_pct = 100 * data.efficiency

    def eq8(x: FloatArray) -> FloatArray:
        c, m1, m2, a1, a2 = x
        offset = efficiency_offset_percent(c, a1, a2, data.n1, data.n2, n1_ref, n2_ref)
        return efficiency_percent(offset, m1, m2, data.torque, data.speed)

    x0 = [getattr(base.efficiency, k) for k in EFFICIENCY_KEYS]
    lower, upper = _bounds("efficiency", EFFICIENCY_KEYS)
    # A teeth count the data do not vary cannot be fitted: its coefficient is kept.
    teeth_vary = (np.ptp(data.n1) > 0, np.ptp(data.n2) > 0)
    for i, vary in ((3, teeth_vary[0]), (4, teeth_vary[1])):
        if not vary:
            lower[i], upper[i] = x0[i] - 1e-9, x0[i] + 1e-9
    x, jac, res = _solve(lambda p: eq8(p) - eta_pct, x0, lower, upper, "eq. 8", len(data))
    values: dict[str, float | str] = {f"efficiency.{k}": float(v) for k, v in zip(EFFICIENCY_KEYS, x, strict=True)}
    kept = frozenset(f"efficiency.{name}" for name, vary in (("a1", teeth_vary[0]), ("a2", teeth_vary[1])) if not vary)
    # A kept constant has no standard error: the fit did not move it.
    errors = {
        k: v
        for k, v in _standard_errors(jac, res, [f"efficiency.{k}" for k in EFFICIENCY_KEYS]).items()
        if k not in kept
    }
    return FitResult(values, [_errors("efficiency (eq. 8)", eq8(x), eta_pct)], errors, kept)


def _fit_slack_tension(data: Data, slack: FloatArray, base: ChainParams, result: FitResult) -> None:
    """Eq. 12 to the measured slack tension, added to ``result``."""

    def eq12(p: FloatArray) -> FloatArray:
        n, a, b, c, d = p
        return slack_tension_N(data.torque, data.speed, n, slack_speed_coefficient(a, data.n1), b, c, data.n1 - d)

    x0 = [getattr(base.slack_tension, k) for k in SLACK_KEYS]
    lo, hi = _bounds("slack_tension", SLACK_KEYS)
    # d must stay above the largest driving sprocket, where T_s would change sign.
    lo[4] = max(lo[4], float(data.n1.max()) + 1.0)
    x0[4] = min(max(x0[4], lo[4] + 1.0), hi[4])
    p, jac, res = _solve(lambda q: (eq12(q) - slack) / np.maximum(np.abs(slack), 1.0), x0, lo, hi, "eq. 12", len(data))
    result.values.update({f"slack_tension.{k}": float(v) for k, v in zip(SLACK_KEYS, p, strict=True)})
    result.standard_errors.update(_standard_errors(jac, res, [f"slack_tension.{k}" for k in SLACK_KEYS]))
    result.report.append(_errors("slack tension (eq. 12)", eq12(p), slack))


def _fit_tension_efficiency(
    data: Data, eta_t: FloatArray, reduced: bool, report: list[str]
) -> tuple[dict[str, float | str], dict[str, float]]:
    eta, n1, n2 = data.efficiency, data.n1, data.n2
    if reduced:
        # eta_T = eta + k1 (1 - eta), k1 = c01 + c1 N1 + c2 N2
        basis = np.column_stack([1 - eta, n1 * (1 - eta), n2 * (1 - eta)])
        target = eta_t - eta
        keys: tuple[str, ...] = ("c01", "c1", "c2")
    else:
        basis = np.column_stack([np.ones_like(eta), n1, n2, eta, n1 * eta, n2 * eta])  # eq. 11
        target = eta_t
        keys = TENSION_EFFICIENCY_KEYS
    if len(eta) <= len(keys):
        raise CalibrationError(f"eq. 11: {len(eta)} points are too few for {len(keys)} constants")
    coef, *_ = np.linalg.lstsq(basis, target, rcond=None)
    if not np.all(np.isfinite(coef)):
        raise CalibrationError("eq. 11: the fit did not converge")
    model = basis @ coef + (eta if reduced else 0.0)
    report.append(_errors("tension efficiency (eq. 11)", model, eta_t))
    names = [f"tension_efficiency.{k}" for k in keys]
    errors = _standard_errors(basis, model - eta_t, names)
    k1 = coef[0] + coef[1] * n1 + coef[2] * n2
    if np.any((k1 < 0.05) | (k1 > 0.45)):
        report.append(f"warning: fitted k1 spans {k1.min():.3f}-{k1.max():.3f}, outside the paper's 0.1-0.3")
    fitted: dict[str, float | str] = {n: float(v) for n, v in zip(names, coef, strict=True)}
    return fitted, errors


def fit_teeth_coefficients(data: Data, base: ChainParams, map_efficiency: FloatArray) -> FitResult:
    """The few-tests mode: a1 and a2 from tests on other sprockets, with the
    speed-torque part given by the reference pair's map (the conclusions:
    two tests differing in driving teeth give a1, a third with other driven
    teeth gives a2).  ``map_efficiency`` is the map at each test's speed and
    torque, as a fraction."""
    d1 = teeth_angle_difference_rad(base.reference_driving_teeth, data.n1)
    d2 = teeth_angle_difference_rad(base.reference_driven_teeth, data.n2)
    basis = np.column_stack([d1, d2])
    if len(data) < 2 or np.linalg.matrix_rank(basis) < 2:
        raise CalibrationError(
            "few-tests mode: need tests that differ from the reference pair in driving teeth and, in another "
            "test, in driven teeth"
        )
    target = 100 * (data.efficiency - map_efficiency)
    (a1, a2), *_ = np.linalg.lstsq(basis, target, rcond=None)
    model = map_efficiency + (a1 * d1 + a2 * d2) / 100
    return FitResult(
        {"efficiency.a1": float(a1), "efficiency.a2": float(a2)},
        [_errors("efficiency (map + eq. 8 teeth terms)", model, data.efficiency)],
    )
