"""The reference vehicle graph in one process: engine, coupled chain and
motorcycle stepped together at one rate, with the causality of the graph
over DDS (each model steps on the others' outputs of the last tick).
Plain Python, no ROS: the oracles of the graph's tests and the demo's
figures come from here and from the graph's recordings alike.

A ride is the driver's script (``Ride``): a launch as riders do it (the
throttle wide open, launch control holding the engine at its launch speed
while the clutch is let out), the gears shifted by the engine's schedule,
wheelie control holding the front down, a throttle chop at a given time and
engine braking to the end.  The rider aids (``electronics``) sit between
the script and the engine, as in the graph, where engine_sim runs them.  ``ride_figures`` reads the traces a ride
leaves (from this loop or from a recording of the graph) and gives what a
user asks of a sprocket pair: the 0-100 and 0-200 km/h times, the top
speed, the energy the chain lost, the peak tight-span tension and the
driveline shunt after the chop.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt
from chain_model_py.coupled import CoupledDrive, CoupledState

from chain_model_py import ChainModel

from .electronics import Electronics, ElectronicsParams
from .engine import EngineModel, EngineParams, EngineState
from .vehicle import VehicleModel, VehicleParams, VehicleState

FloatArray = npt.NDArray[np.float64]

KMH = 1.0 / 3.6
"""m/s per km/h."""


@dataclass(frozen=True)
class Ride:
    """The driver's script, s from the start: the throttle wide open from
    the start with the clutch lever in for ``rev_s`` (the engine revs to
    launch control's speed), then the clutch let out linearly over
    ``launch_s`` (launch control holds the engine meanwhile), the throttle
    closed at ``chop_s`` and kept closed to ``end_s``; no brake.  A ride's
    figures count from the lever's first movement, as a test's timing
    starts with the motorcycle's."""

    launch_s: float = 1.0
    chop_s: float = 40.0
    end_s: float = 43.0
    rev_s: float = 0.0

    def controls(self, t: float) -> tuple[float, float]:
        """(throttle, clutch) at time t, both 0-1."""
        out = t - self.rev_s
        clutch = min(1.0, max(0.0, out / self.launch_s)) if self.launch_s > 0.0 else float(out >= 0.0)
        return (1.0 if t < self.chop_s else 0.0), clutch


class RiderScript(Protocol):
    """What a ride needs of its rider: the controls at each time, the
    ride's end, the throttle chop and the lever's first movement, s."""

    @property
    def end_s(self) -> float: ...
    @property
    def chop_s(self) -> float: ...
    @property
    def rev_s(self) -> float: ...
    def controls(self, t: float) -> tuple[float, float]: ...


@dataclass(frozen=True)
class RecordedRide:
    """A rider's throttle and clutch as a recording holds them, each held
    from one sample to the next (as the graph holds its inputs), ns from the
    ride's start. The lever's first movement is the tick before the clutch
    first leaves 0; the chop, the throttle's last fall to 0 (the end if it
    never falls)."""

    throttle_ns: tuple[int, ...]
    throttle: tuple[float, ...]
    clutch_ns: tuple[int, ...]
    clutch: tuple[float, ...]
    end_ns: int
    tick_ns: int = 1_000_000

    def __post_init__(self) -> None:
        for name, times, values in (
            ("throttle", self.throttle_ns, self.throttle),
            ("clutch", self.clutch_ns, self.clutch),
        ):
            if not times or len(times) != len(values) or list(times) != sorted(times):
                raise ValueError(f"a recorded ride needs {name} samples in time order")
            if not all(0.0 <= v <= 1.0 for v in values):
                raise ValueError(f"a recorded ride's {name} must stay within 0 to 1")

    @property
    def end_s(self) -> float:
        return self.end_ns * 1e-9

    @property
    def rev_s(self) -> float:
        moved = next((t for t, c in zip(self.clutch_ns, self.clutch, strict=True) if c > 0.0), None)
        return 0.0 if moved is None else max(0, moved - self.tick_ns) * 1e-9

    @property
    def chop_s(self) -> float:
        last_open = max((i for i, v in enumerate(self.throttle) if v > 0.0), default=None)
        if last_open is None or last_open + 1 == len(self.throttle):
            return self.end_s
        return self.throttle_ns[last_open + 1] * 1e-9

    def controls(self, t: float) -> tuple[float, float]:
        """(throttle, clutch) at time t, held from the last sample (0 before the first)."""
        t_ns = round(t * 1e9)
        held = []
        for times, values in ((self.throttle_ns, self.throttle), (self.clutch_ns, self.clutch)):
            i = bisect.bisect_right(times, t_ns) - 1
            held.append(values[i] if i >= 0 else 0.0)
        return held[0], held[1]


class Sample(NamedTuple):
    """One tick of the loop."""

    time_s: float
    engine: EngineState
    drive: CoupledState
    vehicle: VehicleState
    throttle: float
    """The throttle the engine got (the rider's, less what the aids took)."""


class ClosedLoop:
    """Engine, chain and vehicle, each stepped explicitly on the others'
    last outputs, as the three nodes of the graph step on the messages of
    the last tick; the rider aids (``electronics``, None: none) on the
    engine's and the vehicle's outputs of the last tick, as engine_sim runs
    them."""

    def __init__(
        self,
        engine: EngineParams,
        vehicle: VehicleParams,
        chain: ChainModel,
        gear: int = 1,
        hub_speed_rad_s: float = 0.0,
        electronics: ElectronicsParams | None = None,
    ) -> None:
        ratio = chain.params.driving_teeth / chain.params.driven_teeth
        self.engine = EngineModel(engine, gear, hub_speed_rad_s / ratio)
        self.vehicle = VehicleModel(vehicle, hub_speed_rad_s)
        self.drive = CoupledDrive(chain)
        self.electronics = None if electronics is None else Electronics(electronics)
        self.time_s = 0.0
        self.last = Sample(0.0, self.engine.state, self.drive.step(0.0, *self._speeds()), self.vehicle.state, 0.0)

    def _speeds(self) -> tuple[float, float]:
        return self.engine.state.countershaft_speed_rad_s, self.vehicle.state.hub_speed_rad_s

    def step(self, dt_s: float, throttle: float, clutch: float = 1.0, brake_Nm: float = 0.0) -> Sample:
        """One tick of ``dt_s``: the chain on the speeds of the last tick,
        then the engine (its throttle through the rider aids, on the
        engine's and the vehicle's states of the last tick) and the vehicle
        on the chain's torques of the last tick."""
        last = self.last
        load, hub = last.drive.load_torque_Nm, last.drive.hub_torque_Nm
        if self.electronics is not None:
            e, v = last.engine, last.vehicle
            throttle, clutch = self.electronics.step(
                dt_s, throttle, clutch, e.crank_speed_rad_s, e.clutch_locked, v.front_load_N
            )
        drive = self.drive.step(dt_s, *self._speeds())
        engine = self.engine.step(dt_s, load, throttle, None, clutch)
        vehicle = self.vehicle.step(dt_s, hub, brake_Nm)
        self.time_s += dt_s
        self.last = Sample(self.time_s, engine, drive, vehicle, throttle)
        return self.last


def ride_controls(script: RiderScript, dt_s: float = 1e-3) -> list[tuple[float, float]]:
    """(throttle, clutch) of each tick k = 0, 1, ... to the script's end: the
    script at k dt_s, held over the step that ends there (a lockstep
    conductor publishes them before that tick's clock)."""
    return [script.controls(k * dt_s) for k in range(round(script.end_s / dt_s) + 1)]


def ride(loop: ClosedLoop, script: RiderScript, dt_s: float = 1e-3) -> list[Sample]:
    """The loop driven by ``script`` from its start to its end, one sample a tick."""
    samples = [loop.last]
    for throttle, clutch in ride_controls(script, dt_s)[1:]:
        samples.append(loop.step(dt_s, throttle, clutch))
    return samples


class Traces(NamedTuple):
    """What a ride leaves, one entry a tick: the graph's outputs."""

    time_s: FloatArray
    speed_m_s: FloatArray
    """Vehicle speed."""
    hub_torque_Nm: FloatArray
    tight_tension_N: FloatArray
    loss_power_W: FloatArray
    """The paper's loss power of the chain at its operating point."""
    chain_force_N: FloatArray
    """0 while the chain is slack (within its lash, or a span lifted off by its damper)."""


def traces(samples: list[Sample]) -> Traces:
    """The traces of a ride of the loop in this process."""
    return Traces(
        np.array([s.time_s for s in samples]),
        np.array([s.vehicle.speed_m_s for s in samples]),
        np.array([s.drive.hub_torque_Nm for s in samples]),
        np.array([s.drive.result.tight_tension_N for s in samples]),
        np.array([s.drive.result.loss_power_W for s in samples]),
        np.array([s.drive.chain_force_N for s in samples]),
    )


class RideFigures(NamedTuple):
    """What a ride says about a sprocket pair."""

    time_to_100_kmh_s: float
    """nan if never reached."""
    time_to_200_kmh_s: float
    top_speed_kmh: float
    """The highest vehicle speed before the chop."""
    chain_loss_J: float
    """The paper's chain losses integrated over the ride."""
    peak_tight_tension_N: float
    shunt_peak_to_peak_Nm: float
    """The hub torque's swing in the second after the chop."""
    shunt_frequency_Hz: float
    """The frequency of its ringing once the chain stays taut (after the
    last crossing of the lash in that second); nan if it does not ring."""


def time_to_speed_s(t: FloatArray, v: FloatArray, speed_m_s: float) -> float:
    """The first time ``v`` reaches ``speed_m_s``, interpolated between ticks, s (nan if never)."""
    above = np.flatnonzero(v >= speed_m_s)
    if above.size == 0:
        return math.nan
    k = int(above[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (speed_m_s - v[k - 1]) * (t[k] - t[k - 1]) / (v[k] - v[k - 1]))


def ring_frequency_Hz(t: FloatArray, x: FloatArray, smoothing_s: float = 0.005) -> float:
    """The frequency of a decaying oscillation of ``x``, from the spacing of
    its extrema (maxima and minima alternate, half a period apart), Hz.

    The samples are put on an even grid and averaged over ``smoothing_s``
    first, so that a recording's uneven ticks and the tick-to-tick wiggle
    they leave do not make extrema of their own.  The ringing ends at the
    first swing under a tenth of the first one, so that a slow drift and
    the flat tail's rounding do not count.  nan with fewer than three
    extrema."""
    if len(t) < 5:
        return math.nan
    step = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1], step)
    width = max(1, round(smoothing_s / step))
    y = np.convolve(np.interp(grid, t, x), np.ones(width) / width, mode="valid")
    grid = grid[(width - 1) // 2 : (width - 1) // 2 + len(y)]
    slope = np.sign(np.diff(y))
    turns = np.flatnonzero(slope[1:] * slope[:-1] < 0) + 1
    if turns.size < 3:
        return math.nan
    swings = np.abs(np.diff(y[turns]))
    small = np.flatnonzero(swings < 0.1 * swings[0])
    turns = turns[: small[0] + 1] if small.size else turns
    if turns.size < 3:
        return math.nan
    # Each extremum's time to a fraction of a step: the vertex of the
    # parabola through it and its neighbours.
    before, at, after = y[turns - 1], y[turns], y[turns + 1]
    curvature = before - 2.0 * at + after
    shift = np.divide(0.5 * (before - after), curvature, out=np.zeros_like(at), where=curvature != 0.0)
    times = grid[turns] + shift * step
    return float(1.0 / (2.0 * np.mean(np.diff(times))))


def ride_figures(tr: Traces, script: RiderScript) -> RideFigures:
    """The figures of a ride's traces (any tick spacing)."""
    t, v = tr.time_s, tr.speed_m_s
    before = t < script.chop_s
    after = (t >= script.chop_s) & (t < script.chop_s + 1.0)
    shunt = tr.hub_torque_Nm[after]
    slack = np.flatnonzero(after & (tr.chain_force_N == 0.0))
    taut = after & (t > t[slack[-1]]) if slack.size else after
    return RideFigures(
        time_to_speed_s(t, v, 100.0 * KMH) - script.rev_s,
        time_to_speed_s(t, v, 200.0 * KMH) - script.rev_s,
        float(np.max(v[before]) / KMH) if before.any() else math.nan,
        float(np.trapezoid(tr.loss_power_W, t)),
        float(np.max(tr.tight_tension_N)),
        float(np.ptp(shunt)) if shunt.size else math.nan,
        ring_frequency_Hz(t[taut], tr.hub_torque_Nm[taut]) if taut.sum() > 3 else math.nan,
    )
