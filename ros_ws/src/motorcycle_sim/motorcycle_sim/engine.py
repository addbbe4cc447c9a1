"""Engine, clutch and gearbox of a motorcycle, up to the countershaft
(the driving sprocket).  Plain Python, no ROS.

Two bodies joined by a friction clutch:

- the **crank side**, inertia J_e (crank, flywheel, alternator rotor, clutch
  basket; kg·m² at the crank), speed w_e (rad/s):
  J_e dw_e/dt = T_eng(w_e, throttle) - T_cl
- the **countershaft side**, inertia J_g (gearbox shafts and gears, kg·m²
  at the countershaft), speed w_cs (rad/s, the driving sprocket's):
  J_g dw_cs/dt = i T_cl - T_load,
  with the overall ratio i = i_primary · i_gear (crank turns per countershaft
  turn), T_cl the clutch torque at the crank and T_load the chain's load on
  the driving sprocket.

**Transmission efficiency.**  The primary gears (eta_p) and the gearbox
(eta_g) lose constant fractions of the power they carry, lumped at the
countershaft side of the clutch: with eta = eta_p eta_g the countershaft
gets i eta T_cl while power flows from the crank to the countershaft
(T_cl w_cs >= 0) and i T_cl / eta while the countershaft drives the crank
(overrun, engine braking), so that the loss, T_cl i w_cs (1 - eta^s) with
s = +1 or -1, always takes energy and never gives it.  The loss is booked
as ``transmission_loss_J``.

**Clutch.**  Engagement e in [0, 1] gives a capacity e · clutch_capacity_Nm
(expressed at the crank).  While locked (w_e = i w_cs) the two bodies are
one, J = eta^s J_e i² + J_g, driven by eta^s i T_eng:
J dw_cs/dt = eta^s i T_eng - T_load, which is the driving-sprocket
equation of the chain's coupled mode with the crank inertia reflected
(J_e (i_primary i_gear)² + J_g at eta = 1).  It stays locked
while the torque that keeps it locked, T_eng - J_e i dw_cs/dt, is within
the capacity; otherwise it slips with T_cl = capacity · sgn(slip) and each
body integrates alone.  When the slip changes sign within a step the clutch
locks at the speed that conserves the two bodies' angular momentum, and the
kinetic energy that costs is a clutch loss.  A fully open clutch (e = 0)
therefore decouples the two sides: the crank integrates alone on the
engine's torque, the countershaft sees zero engine torque and only J_g
against the chain.  A gear change keeps both speeds (the dogs tie the
countershaft to the chain and the wheel) and unlocks the clutch, which then
slips until the crank has the new gear's speed: the shock of a shift is
spent in the clutch, in the books, and the chain sees at most
i · capacity.

**Engine torque** at the crank, N*m: T_eng = throttle · T_full(w_e) -
(1 - throttle) · c · w_e below the rev limiter, and -c · w_e at or above it
(fuel cut: the engine is motored).  T_full is the full-load (brake, net)
curve, linear between its points, its first torque held from 0 up to its
first speed (no idle or stall model: the engine does not stall), zero above
its last speed and for w_e < 0.  c (N*m*s/rad) is the closed-throttle
engine braking (friction and pumping), proportional to crank speed, so that
it vanishes at rest and never reverses the crank by itself; the full-load
curve is a net torque, so the friction is already in it at full throttle.

**Step.**  ``EngineModel.step(dt, load_torque_Nm, ...)`` is explicit Euler
on the torques at the start of the step (the chain's last load torque):
the graph loop's step limit (``chain-model dynamics``,
``chain_model_py.dynamics.max_stable_step_s``) assumes exactly this.  Works and the clutch
loss use the step's mean speeds, (w_old + w_new)/2, which makes the books
close to rounding: engine work = load work + clutch loss + transmission
loss + change of kinetic energy (1/2 J_e w_e² + 1/2 J_g w_cs²).

**Shift schedule** (optional): with upshift_speed_rad_s > 0 the model
changes gear itself, up when the crank speed in the current gear,
i · w_cs, reaches upshift_speed_rad_s, down when it falls below
downshift_speed_rad_s; a gear input is then ignored.

Default parameters: the Ducati Panigale V4 S (2018-2019), from the maker's
published figures where there are any, estimates elsewhere (see
``EngineParams`` and params/engine_sim.yaml).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from itertools import pairwise
from typing import Any, NamedTuple

from .coulomb import sign
from .paramset import field_values, from_field_values

RPM = math.pi / 30.0
MAX_CURVE_POINTS = 1000
"""Knots of a full-load curve at most: a curve is read at every step."""
MAX_ENGINE_TORQUE_NM = 10_000.0
"""The largest full-load torque taken, N*m: a truck diesel's few thousand
with room to spare; more would integrate a crank speed of inf."""
MAX_ENGINE_SPEED_RAD_S = 10_000.0
"""The largest curve speed and rev limit taken, rad/s (about 95 000 rpm)."""
"""rad/s per rev/min."""


def _rad_s(*rpm: float) -> tuple[float, ...]:
    return tuple(round(r * RPM, 2) for r in rpm)


@dataclass(frozen=True)
class EngineParams:
    """Validated engine, clutch and gearbox parameters (SI units).

    Defaults: the Ducati Panigale V4 S (2018-2019, 1103 cc V4), the
    sources in params/engine_sim.yaml:

    - torque curve: the maker's peaks, 124 N*m at 10000 rpm and 157.5 kW
      (214 CV) at 13000 rpm (115.7 N*m there); the shape between and the
      ends (1000 and 14500 rpm) are an estimate of a smooth full-load curve
      through them; the limiter at 14500 rpm (1518.44 rad/s), where the
      press launch's testers shifted (an estimate of the cut itself);
    - engine braking 0.024 N*m*s/rad: 25 N*m at 10000 rpm, the order of a
      1 L engine's motoring friction and pumping at closed throttle (friction
      mean effective pressure 2-3 bar: T = p V / (4 pi)) - an estimate;
    - crank inertia 0.015 kg·m² (crank, flywheel, alternator rotor, clutch
      basket, at the crank) and gearbox inertia 0.02 kg·m² (at the
      countershaft): order-of-magnitude estimates, no published figure;
    - primary 1.80 and gears 38/14, 36/17, 33/19, 32/21, 30/22, 30/24: the
      maker's technical data as quoted in params/engine_sim.yaml;
    - primary gears 98 % and gearbox 97 % efficient: estimates of spur
      gears' and a constant-mesh box's losses, chosen so that crank to
      countershaft loses 5 % and, with the chain, crank to wheel about 7 %
      (the order of a superbike dyno comparison's 193 hp at the crank
      against 180 hp at the wheel, unattributed);
    - clutch capacity 250 N*m at the crank: about twice the peak torque,
      the usual sizing margin of a wet multi-plate clutch - an estimate.
    """

    curve_speed_rad_s: tuple[float, ...] = _rad_s(
        1000, 3000, 5000, 7000, 9000, 10000, 11000, 12000, 13000, 14000, 14500
    )
    """Crank speeds of the full-load curve, rad/s, strictly increasing."""
    curve_torque_Nm: tuple[float, ...] = (50.0, 68.0, 85.0, 102.0, 119.0, 124.0, 122.0, 119.5, 115.7, 103.0, 96.0)
    """Full-load (net) crank torque at those speeds, N*m."""
    rev_limit_rad_s: float = round(14500 * RPM, 2)
    """Rev limiter: fuel cut at and above this crank speed, rad/s."""
    engine_braking_Nm_s_per_rad: float = 0.024
    """Closed-throttle drag per crank speed, N*m*s/rad."""
    crank_inertia_kgm2: float = 0.015
    """Crank-side inertia at the crank, kg·m²."""
    gearbox_inertia_kgm2: float = 0.02
    """Countershaft-side inertia (gearbox past the clutch) at the countershaft, kg·m²."""
    primary_ratio: float = 1.8
    """Crank turns per clutch-basket turn."""
    gear_ratios: tuple[float, ...] = (2.714, 2.118, 1.737, 1.524, 1.364, 1.25)
    """Gearbox input turns per countershaft turn, first gear first."""
    primary_efficiency: float = 0.98
    """Power the primary gears pass on, a fraction in (0, 1]."""
    gearbox_efficiency: float = 0.97
    """Power the gearbox passes on, a fraction in (0, 1]."""
    clutch_capacity_Nm: float = 250.0
    """Torque the fully engaged clutch holds, at the crank, N*m."""
    upshift_speed_rad_s: float = 0.0
    """Shift schedule: shift up at this crank speed, rad/s (0: off, gear input rules)."""
    downshift_speed_rad_s: float = 0.0
    """Shift schedule: shift down below this crank speed, rad/s."""
    _knots: tuple[tuple[float, ...], tuple[float, ...]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "curve_speed_rad_s", tuple(float(v) for v in self.curve_speed_rad_s))
        object.__setattr__(self, "curve_torque_Nm", tuple(float(v) for v in self.curve_torque_Nm))
        object.__setattr__(self, "gear_ratios", tuple(float(v) for v in self.gear_ratios))
        problem = self._problem()
        if problem:
            raise ValueError(problem)
        object.__setattr__(self, "_knots", (self.curve_speed_rad_s, self.curve_torque_Nm))

    def _problem(self) -> str | None:
        s, t = self.curve_speed_rad_s, self.curve_torque_Nm
        scalars = {
            f.name: getattr(self, f.name) for f in fields(self) if f.init and isinstance(getattr(self, f.name), float)
        }
        for name, value in scalars.items():
            if not math.isfinite(value):
                return f"{name}: {value} is not finite"
        arrays = {"curve_speed_rad_s": s, "curve_torque_Nm": t, "gear_ratios": self.gear_ratios}
        for name, values in arrays.items():
            if not all(math.isfinite(v) for v in values):
                return f"{name}: every value must be finite"
        if len(s) > MAX_CURVE_POINTS:
            return f"curve_speed_rad_s and curve_torque_Nm: at most {MAX_CURVE_POINTS} points (got {len(s)})"
        if len(s) < 2 or len(s) != len(t):
            return (
                f"curve_speed_rad_s and curve_torque_Nm: need the same length, at least 2 (got {len(s)} and {len(t)})"
            )
        if s[0] < 0.0 or any(b <= a for a, b in pairwise(s)):
            return "curve_speed_rad_s: must be non-negative and strictly increasing"
        if any(not 0.0 <= v <= MAX_ENGINE_TORQUE_NM for v in t):
            return f"curve_torque_Nm: a full-load torque must be within [0, {MAX_ENGINE_TORQUE_NM:g}] N*m"
        if s[-1] > MAX_ENGINE_SPEED_RAD_S:
            return f"curve_speed_rad_s: at most {MAX_ENGINE_SPEED_RAD_S:g} rad/s"
        if not 0.0 < self.rev_limit_rad_s <= MAX_ENGINE_SPEED_RAD_S:
            return f"rev_limit_rad_s: must be > 0 and at most {MAX_ENGINE_SPEED_RAD_S:g}"
        if self.engine_braking_Nm_s_per_rad < 0.0:
            return "engine_braking_Nm_s_per_rad: must be >= 0"
        if self.crank_inertia_kgm2 <= 0.0 or self.gearbox_inertia_kgm2 <= 0.0:
            return "crank_inertia_kgm2 and gearbox_inertia_kgm2: must be > 0"
        if self.primary_ratio <= 0.0:
            return "primary_ratio: must be > 0"
        if not 1 <= len(self.gear_ratios) <= 10 or any(g <= 0.0 for g in self.gear_ratios):
            return "gear_ratios: 1 to 10 ratios, each > 0"
        if not (0.0 < self.primary_efficiency <= 1.0 and 0.0 < self.gearbox_efficiency <= 1.0):
            return "primary_efficiency and gearbox_efficiency: must be within (0, 1]"
        if self.clutch_capacity_Nm < 0.0:
            return "clutch_capacity_Nm: must be >= 0"
        up, down = self.upshift_speed_rad_s, self.downshift_speed_rad_s
        if up < 0.0 or down < 0.0:
            return "upshift_speed_rad_s and downshift_speed_rad_s: must be >= 0"
        if up > 0.0:
            if up > self.rev_limit_rad_s:
                return "upshift_speed_rad_s: above rev_limit_rad_s, it would never shift"
            g = self.gear_ratios
            drop = min((b / a for a, b in pairwise(g)), default=1.0)
            if down >= up * drop:
                return (
                    f"downshift_speed_rad_s: must be below upshift_speed_rad_s times the smallest ratio step "
                    f"({up * drop:.6g} rad/s), or the schedule hunts between gears"
                )
        return None

    @classmethod
    def from_values(cls, values: dict[str, Any]) -> EngineParams:
        """Parameters from a mapping of field names (unknown names are an error)."""
        return from_field_values(cls, values, "an engine parameter")

    def values(self) -> dict[str, Any]:
        return field_values(self)

    @property
    def gears(self) -> int:
        return len(self.gear_ratios)

    def ratio(self, gear: int) -> float:
        """Overall ratio i = i_primary · i_gear (crank turns per countershaft turn)."""
        return self.primary_ratio * self.gear_ratios[gear - 1]

    @property
    def efficiency(self) -> float:
        """Crank to countershaft: eta = eta_primary · eta_gearbox."""
        return self.primary_efficiency * self.gearbox_efficiency

    def reflected_inertia_kgm2(self, gear: int) -> float:
        """The locked driveline's inertia at the countershaft: J_e i² + J_g, kg·m²
        (as the chain's step limit sees it, without the gears' losses)."""
        i = self.ratio(gear)
        return self.crank_inertia_kgm2 * i * i + self.gearbox_inertia_kgm2


def full_load_torque_Nm(p: EngineParams, crank_speed_rad_s: float) -> float:
    """The full-load curve at a crank speed: linear between points, the first
    torque held below the first speed, 0 above the last and below 0."""
    s, t = p._knots
    w = crank_speed_rad_s
    if w < 0.0 or w > s[-1]:
        return 0.0
    if w <= s[0]:
        return t[0]
    k = bisect_right(s, w) - 1
    if k >= len(s) - 1:
        return t[-1]
    return t[k] + (t[k + 1] - t[k]) * (w - s[k]) / (s[k + 1] - s[k])


def engine_torque_Nm(p: EngineParams, crank_speed_rad_s: float, throttle: float) -> float:
    """Crank torque, N*m: throttle · T_full - (1 - throttle) · c · w below the
    limiter, the motored -c · w at and above it."""
    drag = p.engine_braking_Nm_s_per_rad * crank_speed_rad_s
    if crank_speed_rad_s >= p.rev_limit_rad_s:
        return -drag
    return throttle * full_load_torque_Nm(p, crank_speed_rad_s) - (1.0 - throttle) * drag


class EngineState(NamedTuple):
    """The engine after a step.  Energies are totals since the start, J."""

    countershaft_speed_rad_s: float
    """Driving-sprocket speed."""
    crank_speed_rad_s: float
    drive_torque_Nm: float
    """The torque the engine side puts on the countershaft's inertia: eta^s i
    T_eng while the clutch is locked (inertia eta^s J_e i² + J_g), eta^s i
    T_cl while it slips (inertia J_g); 0 with the clutch open."""
    engine_torque_Nm: float
    """T_eng at the crank."""
    gear: int
    clutch_locked: bool
    engine_work_J: float
    """Work of T_eng on the crank (negative while engine braking)."""
    load_work_J: float
    """Work done on the load (the chain) by the countershaft."""
    clutch_loss_J: float
    kinetic_energy_J: float
    """1/2 J_e w_e² + 1/2 J_g w_cs²."""
    transmission_loss_J: float
    """Lost in the primary gears and the gearbox (never negative)."""


def _power_direction(eta: float, clutch_torque: Callable[[float], tuple[float, float]]) -> tuple[float, float, float]:
    """The gears' factor eta^s for the power's direction over a step, with
    the clutch torque (N*m at the crank) and the countershaft's mean speed
    (rad/s) that ``clutch_torque(factor)`` gives for it: eta while power
    flows to the countershaft (T_cl w_cs >= 0), 1/eta while it flows back
    to the crank; 1 (no loss) in the rare step where neither is consistent,
    the torque's sign flipping with the factor."""
    t_cl, mean = clutch_torque(eta)
    if t_cl * mean >= 0.0:
        return eta, t_cl, mean
    t_cl, mean = clutch_torque(1.0 / eta)
    if t_cl * mean <= 0.0:
        return 1.0 / eta, t_cl, mean
    t_cl, mean = clutch_torque(1.0)
    return 1.0, t_cl, mean


class EngineModel:
    """The engine, clutch and gearbox, stepped explicitly (see the module)."""

    def __init__(self, params: EngineParams, gear: int = 1, countershaft_speed_rad_s: float = 0.0) -> None:
        self._p = params
        if not 1 <= gear <= params.gears:
            raise ValueError(f"gear: {gear} is not 1..{params.gears}")
        self._gear = gear
        self._w_cs = countershaft_speed_rad_s
        self._w_e = params.ratio(gear) * countershaft_speed_rad_s
        self._locked = True
        self._engine_work = 0.0
        self._load_work = 0.0
        self._clutch_loss = 0.0
        self._transmission_loss = 0.0
        self._last = self._state(0.0, 0.0)

    @property
    def params(self) -> EngineParams:
        return self._p

    @property
    def gear(self) -> int:
        return self._gear

    @property
    def state(self) -> EngineState:
        return self._last

    def set_params(self, params: EngineParams) -> None:
        """New parameters between steps; the speeds stay (a new ratio slips the
        clutch).  New inertias change the kinetic energy at once, so the totals
        no longer close across the change (the later steps' increments do)."""
        self._p = params
        self._shift(min(self._gear, params.gears))
        if self._locked and self._w_e != params.ratio(self._gear) * self._w_cs:
            self._locked = False

    def _shift(self, gear: int) -> None:
        if gear != self._gear:
            self._gear = gear
            # The speeds stay; the clutch slips until the crank has the new gear's speed.
            self._locked = False

    def _kinetic_J(self) -> float:
        p = self._p
        # w * w, not w**2: a diverged speed then gives inf, which the node refuses to publish, not OverflowError.
        return 0.5 * (p.crank_inertia_kgm2 * self._w_e * self._w_e + p.gearbox_inertia_kgm2 * self._w_cs * self._w_cs)

    def _state(self, drive: float, engine: float) -> EngineState:
        return EngineState(
            self._w_cs,
            self._w_e,
            drive,
            engine,
            self._gear,
            self._locked,
            self._engine_work,
            self._load_work,
            self._clutch_loss,
            self._kinetic_J(),
            self._transmission_loss,
        )

    def step(
        self,
        dt: float,
        load_torque_Nm: float,
        throttle: float = 1.0,
        gear: int | None = None,
        clutch: float = 1.0,
    ) -> EngineState:
        """Advance by dt (s) with the chain's load torque on the driving
        sprocket (N*m), throttle and clutch engagement in [0, 1] and the
        gear (1..gears; None keeps it; ignored under a shift schedule)."""
        p = self._p
        if not (0.0 <= throttle <= 1.0 and 0.0 <= clutch <= 1.0):
            raise ValueError("throttle and clutch must be within [0, 1]")
        if gear is not None and p.upshift_speed_rad_s <= 0.0:
            if not 1 <= gear <= p.gears:
                raise ValueError(f"gear: {gear} is not 1..{p.gears}")
            self._shift(gear)
        if dt <= 0.0:
            self._last = self._state(self._last.drive_torque_Nm, self._last.engine_torque_Nm)
            return self._last
        i = p.ratio(self._gear)
        cap = clutch * p.clutch_capacity_Nm
        t_eng = engine_torque_Nm(p, self._w_e, throttle)
        slip = self._w_e - i * self._w_cs
        if not self._locked and slip == 0.0 and cap > 0.0:
            self._locked = True
        direction = sign(slip)
        if self._locked:
            needed = self._step_locked(dt, i, t_eng, load_torque_Nm, cap)
            if needed is None:
                self._maybe_schedule()
                return self._last
            self._locked = False
            direction = sign(needed)
        self._step_slipping(dt, i, t_eng, load_torque_Nm, cap, direction)
        self._maybe_schedule()
        return self._last

    def _step_locked(self, dt: float, i: float, t_eng: float, load: float, cap: float) -> float | None:
        """A step with the clutch locked (crank and countershaft as one
        inertia, ratio ``i``) if it holds the crank torque that takes, N*m;
        else that torque, over ``cap``, and nothing is stepped."""
        p = self._p
        je, jg = p.crank_inertia_kgm2, p.gearbox_inertia_kgm2
        w_cs = self._w_cs

        def clutch_torque(factor: float) -> tuple[float, float]:
            acc = (factor * i * t_eng - load) / (factor * je * i * i + jg)
            return t_eng - je * i * acc, w_cs + 0.5 * dt * acc

        factor, needed, mean_cs = _power_direction(p.efficiency, clutch_torque)
        if not abs(needed) <= cap:  # a NaN too: the clutch slips
            return needed
        w_cs_new = 2.0 * mean_cs - w_cs
        self._w_cs, self._w_e = w_cs_new, i * w_cs_new
        self._engine_work += t_eng * i * mean_cs * dt
        self._load_work += load * mean_cs * dt
        self._transmission_loss += needed * i * mean_cs * (1.0 - factor) * dt
        self._last = self._state(factor * i * t_eng, t_eng)
        return None

    def _step_slipping(self, dt: float, i: float, t_eng: float, load: float, cap: float, direction: float) -> None:
        """A step with the clutch slipping, transmitting ``cap`` (N*m) in the
        slip's ``direction``: the crank and the countershaft each on its own."""
        p = self._p
        je, jg = p.crank_inertia_kgm2, p.gearbox_inertia_kgm2
        w_e, w_cs = self._w_e, self._w_cs
        t_cl = cap * direction

        def clutch_torque(factor: float) -> tuple[float, float]:
            return t_cl, w_cs + 0.5 * dt * (factor * i * t_cl - load) / jg

        factor, _, mean_cs = _power_direction(p.efficiency, clutch_torque)
        w_e_new = w_e + dt * (t_eng - t_cl) / je
        w_cs_new = 2.0 * mean_cs - w_cs
        mean_e = 0.5 * (w_e + w_e_new)
        self._engine_work += t_eng * mean_e * dt
        self._load_work += load * mean_cs * dt
        self._clutch_loss += t_cl * (mean_e - i * mean_cs) * dt
        self._transmission_loss += t_cl * i * mean_cs * (1.0 - factor) * dt
        self._w_e, self._w_cs = w_e_new, w_cs_new
        if cap > 0.0 and direction != 0.0 and (w_e_new - i * w_cs_new) * direction <= 0.0:
            self._lock_on_reversal(i)
        self._last = self._state(factor * i * t_cl, t_eng)

    def _lock_on_reversal(self, i: float) -> None:
        """The slip changed sign within the step: lock at the speed that
        conserves the angular momentum; the kinetic energy lost is the clutch's."""
        p = self._p
        je, jg = p.crank_inertia_kgm2, p.gearbox_inertia_kgm2
        before = self._kinetic_J()
        w = (je * i * self._w_e + jg * self._w_cs) / (je * i * i + jg)
        self._w_cs, self._w_e = w, i * w
        self._locked = True
        self._clutch_loss += before - self._kinetic_J()

    def _maybe_schedule(self) -> None:
        p = self._p
        up, down = p.upshift_speed_rad_s, p.downshift_speed_rad_s
        if up <= 0.0:
            return
        in_gear = p.ratio(self._gear) * self._w_cs
        if in_gear >= up and self._gear < p.gears:
            self._shift(self._gear + 1)
        elif in_gear < down and self._gear > 1:
            self._shift(self._gear - 1)
