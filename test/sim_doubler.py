"""A simulation node of the smallest kind, for test_sim_base: x, a coupling
u (u_stamped paces it, and is awaited in lockstep) and joint w's position
(taken by the tick) in, y = gain * x + u + w out, and y's integral over the
simulation's time; x = 13 makes y NaN, a model that diverges, for the guard
against non-finite outputs; run as a script:
``python test/sim_doubler.py --ros-args ...``."""

from __future__ import annotations

from chain_drive import quiet_start  # noqa: F401  first: a signal during the imports below ends the program quietly

# isort: split
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from chain_drive.sim import Findings, HeldInput, SimulationNode, Step, run, spec, spec_table, within
from geometry_msgs.msg import TwistStamped

NODE_NAME = "doubler"
SPECS = spec_table(
    spec("gain", 2.0, "y = gain * x", "", 0.0, 10.0),
    spec("limit", 100.0, "x beyond +-this is rejected", "m", 1.0, 1000.0),
)
HELP = "usage: sim_doubler.py [--ros-args ...]\n\nx, u and w in; y = gain * x + u + w out, and answered on y_stamped.\n"


class Doubler(SimulationNode):
    TASK = "double"
    COUPLING = ("u", "u_stamped")

    def __init__(self) -> None:
        super().__init__(NODE_NAME, SPECS, dynamic=False)
        v = self.values
        self._x = self.inputs.float_input("x", 0.0, within(lambda: -float(v["limit"]), lambda: float(v["limit"]), "m"))
        self._u = self.inputs.coupling_input(0.0, within(lambda: -10.0, lambda: 10.0, "N*m"))
        self._w = HeldInput("w", 0.0, within(lambda: -1.0, lambda: 1.0, "rad"))
        self.inputs.joint_input("w", lambda: "w", {"position": self._w})
        self._p_y, self._m_y = self.outputs.add_float("y")
        self._p_answer = self.outputs.add(TwistStamped, "y_stamped", answer=True)
        self._m_answer = TwistStamped()
        self._integral = 0.0
        self._time_s = 0.0

    def configure(self, values: Mapping[str, Any], startup: bool) -> None:
        self._gain = float(values["gain"])

    def validate(self, values: Mapping[str, Any]) -> None:
        if float(values["gain"]) == 3.0:
            raise ValueError("gain: 3 is unlucky")

    def advance(self, step: Step, t_ns: int) -> bool:
        y = math.nan if self._x.value == 13.0 else self._gain * self._x.value + self._u.value + self._w.value
        for dt_s in self.ticker.substeps_s(step.dt_s):
            self._integral += y * dt_s
        self._time_s += step.dt_s
        self._m_y.data = y
        answer = self._m_answer
        setattr(answer.twist.angular, str(self.values["axis"]), y)
        answer.twist.linear.x = self._time_s
        self.outputs.publish_finite(((self._p_y, self._m_y, y), (self._p_answer, answer, y)))
        return True

    def findings(self, now_ns: int) -> Findings:
        waiting = [] if self._x.received else ["x"]
        kv = [("x", f"{self._x.value:g}"), ("u", f"{self._u.value:g}"), ("integral", f"{self._integral:.9g}")]
        return Findings(kv, waiting=waiting)


def main(args: Sequence[str] | None = None) -> int:
    return run(NODE_NAME, Doubler, HELP, args)


if __name__ == "__main__":
    sys.exit(main())
