"""The paper's validation cases and the operating points a simulator meets
outside the fitted envelope: (title, sprocket set, w_p rad/s, C_p N*m)."""

from __future__ import annotations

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
