"""How params/fit_sample.csv is made: the paper's equations (test/oracle.py,
Tables 1-3) at a grid over its fitted envelope, plus Gaussian noise of
stated size from a seeded generator.  test_cli_examples checks that the
file is this text."""

from __future__ import annotations

import numpy as np

from .oracle import PAPER, equations

SEED = 20240601
DRIVING, DRIVEN = (16, 17, 18), (38, 40, 45)
SPEEDS_RAD_S = (100.0, 300.0, 500.0, 700.0, 900.0)
TORQUES_NM = (30.0, 60.0, 100.0, 150.0, 200.0)
EFFICIENCY_SIGMA = 2e-4
"""Absolute, as a fraction: 0.02 percentage points."""
SLACK_SIGMA, TIGHT_SIGMA = 1e-2, 1e-3
"""Relative to the value."""
HEADER = f"""\
# Sample data for `chain-model fit`: not measurements. The paper's eq. 8, 11, 12
# and 3 with its Tables 1-3 (test/oracle.py) on a grid over its fitted
# envelope: driving teeth {DRIVING}, driven teeth {DRIVEN},
# speeds {SPEEDS_RAD_S} rad/s, torques {TORQUES_NM} N*m; plus Gaussian noise
# from numpy.random.default_rng({SEED}), drawn per row in this order:
# efficiency sigma {EFFICIENCY_SIGMA:g} (absolute fraction), slack tension sigma {SLACK_SIGMA:g} and
# tight tension sigma {TIGHT_SIGMA:g} (relative). Written by test/fit_sample.py.
"""


def fit_sample_text() -> str:
    rng = np.random.default_rng(SEED)
    lines = [HEADER + "speed_rad_s,torque_Nm,driving_teeth,driven_teeth,efficiency,slack_tension_N,tight_tension_N"]
    for n1 in DRIVING:
        for n2 in DRIVEN:
            for w in SPEEDS_RAD_S:
                for c in TORQUES_NM:
                    eta, _, ts, tt = equations(PAPER, n1, n2, w, c)
                    e_noise, s_noise, t_noise = rng.standard_normal(3)
                    eta += EFFICIENCY_SIGMA * e_noise
                    ts *= 1.0 + SLACK_SIGMA * s_noise
                    tt *= 1.0 + TIGHT_SIGMA * t_noise
                    lines.append(f"{w:g},{c:g},{n1},{n2},{eta:.6f},{ts:.3f},{tt:.3f}")
    return "\n".join(lines) + "\n"
