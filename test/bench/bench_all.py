"""`make bench`: run every benchmark, print the figures, write out/bench.json.

Figures, not pass/fail: speed is reported, never asserted in tests.
"""

from __future__ import annotations

import json
import os
import platform
import sys
from pathlib import Path

from . import bench_core

TARGETS = {
    "scalar_step_us": ("<=", 3.0, "us"),
    "numpy_points_per_s": (">=", 20e6, "points/s"),
}


def main() -> int:
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, as the targets are stated
    results: dict[str, float] = {}
    results.update(bench_core.run())
    out = Path(__file__).resolve().parents[2] / "out"
    out.mkdir(exist_ok=True)
    (out / "bench.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    for key, value in results.items():
        op, target, unit = TARGETS.get(key, ("", float("nan"), ""))
        met = (value <= target) if op == "<=" else (value >= target) if op == ">=" else None
        verdict = "" if met is None else ("  (target met)" if met else "  (TARGET MISSED)")
        print(f"{key:<24} {value:14.4g} {unit:<9} target {op} {target:g}{verdict}")
    print(f"wrote {out / 'bench.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
