"""The paper's validation cases and the operating points a simulator meets
outside the fitted envelope: (title, sprocket set, w_p rad/s, C_p N*m), and
the published values each case is checked against."""

from __future__ import annotations

from dataclasses import dataclass

CASES: tuple[tuple[str, str, float, float], ...] = (
    ("Table 5: 20/20 sprockets", "20-20", 308.0, 121.0),
    ("reference pair", "16-40", 100.0, 50.0),
    ("reference pair", "16-40", 300.0, 100.0),
    ("reference pair", "16-40", 500.0, 100.0),
    ("reference pair", "16-40", 700.0, 150.0),
    ("300 km/h run (Table 4)", "15-36", 680.0, 150.0),
    ("idle, clutch out", "16-40", 100.0, 0.0),
    ("closed throttle", "16-40", 500.0, 5.0),
    ("engine braking", "16-40", 500.0, -40.0),
    ("standstill, torque held", "16-40", 0.0, 100.0),
    ("rolling back", "16-40", -5.0, 30.0),
)


@dataclass(frozen=True)
class Reference:
    """Published values of one case: efficiency in percent, tension
    efficiency as a fraction, span tensions in N; None where the source
    gives none."""

    source: str
    efficiency_percent: float | None
    tension_efficiency: float | None
    slack_tension_N: float | None
    tight_tension_N: float | None


REFERENCES: dict[tuple[str, float, float], tuple[Reference, ...]] = {
    # The paper's Table 5 (its η_T cannot be reached from its own Table 2).
    ("20-20", 308.0, 121.0): (
        Reference("paper, Table 5, analytical", 96.71, 0.9795, 272.78, 2608.51),
        Reference("paper, Table 5, multibody", 96.32, 0.9825, 294.79, 2637.73),
    ),
    # The paper's Table 4 prints only the tight-span tension legibly.
    ("15-36", 680.0, 150.0): (
        Reference("paper, Table 4, analytical", None, None, None, 4494.77),
        Reference("paper, Table 4, multibody", None, None, None, 4492.35),
    ),
    # Eq. 8-12 with Tables 1-3 worked by hand (worked-values.md).
    ("16-40", 100.0, 50.0): (Reference("eq. 8-12 by hand", 97.615, 0.97908, 55.29, 1258.50),),
    ("16-40", 300.0, 100.0): (Reference("eq. 8-12 by hand", 96.972, 0.97460, 184.60, 2580.00),),
    ("16-40", 500.0, 100.0): (Reference("eq. 8-12 by hand", 95.829, 0.96662, 448.68, 2824.48),),
    ("16-40", 700.0, 150.0): (Reference("eq. 8-12 by hand", 95.918, 0.96724, 827.45, 4393.43),),
}
"""The published values of the cases that have them, by (set, w_p, C_p)."""
