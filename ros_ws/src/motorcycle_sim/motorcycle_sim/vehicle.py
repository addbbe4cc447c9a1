"""Longitudinal dynamics of a motorcycle, seen from the rear hub.  Plain
Python, no ROS.

One degree of freedom, the rear hub speed w (rad/s); no tyre slip (the
vehicle speed is v = r w, r the rear tyre's rolling radius), no load
transfer, wheelie or stoppie:

    (m r² + J_r + J_f (r / r_f)²) dw/dt = M_hub - r (F_roll + F_aero + m g sin(grade)) - M_brake

- M_hub: the torque on the hub from the chain (N*m, + drives forward);
- F_roll = C_rr m g cos(grade) and M_brake (the rear brake, N*m) act
  against the motion; F_aero = 1/2 rho CdA v |v|;
- the front wheel turns at v / r_f, so its inertia J_f appears at the rear
  hub as J_f (r / r_f)².

**Friction-like at standstill.**  Rolling resistance and the brake are
Coulomb friction: at rest they hold the vehicle against any other torque
up to their size (r C_rr m g cos(grade) + M_brake), so they never start a
motion, and a step that would carry the speed through zero stops it at zero
(the rest of the step is spent at rest).  So neither resistance nor brake
can reverse the motion; only a drive torque or gravity larger than the
friction moves the vehicle from rest (it can roll back down a hill).

**Step.**  ``VehicleModel.step(dt, hub_torque_Nm, brake_torque_Nm)`` is
explicit Euler on the torques at the start of the step (the chain's last hub
torque: the chain node's step limit assumes this).  Works use the step's
mean speed (w_old + w_new)/2 (over the part of the step before a stop at
zero), which makes the books close to rounding: hub work = rolling + aero +
brake + grade (potential) energy + kinetic energy change, kinetic energy
1/2 (m r² + J_r + J_f (r/r_f)²) w².

Default parameters: typical values for a 1000 cc sport motorcycle with a
rider (see ``VehicleParams``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

GRAVITY_M_S2 = 9.80665
"""Standard gravity."""


@dataclass(frozen=True)
class VehicleParams:
    """Validated vehicle parameters (SI units).

    Defaults (typical, not one machine's data): a 1000 cc sport motorcycle
    of about 200 kg wet plus an 80 kg rider (makers publish 190-210 kg
    wet); a 190/55 ZR17 rear tyre, 0.32 m unloaded radius, about 0.31 m
    rolling radius; a 120/70 ZR17 front, about 0.30 m; wheel inertias with
    tyre, discs and sprocket 0.8 (rear) and 0.6 kg·m² (front), the order of
    the values in motorcycle-dynamics texts (e.g. Cossalter, *Motorcycle
    Dynamics*) - estimates; C_rr 0.015 (a sport tyre on asphalt, typical
    0.01-0.02); CdA 0.30 m² (a superbike with the rider tucked in, typical
    0.25-0.35 m²); air 1.2 kg/m³ (sea level, 20 °C); a flat road.
    """

    mass_kg: float = 280.0
    """Vehicle with rider."""
    wheel_radius_m: float = 0.31
    """Rear tyre's rolling radius."""
    rear_wheel_inertia_kgm2: float = 0.8
    front_wheel_inertia_kgm2: float = 0.6
    front_wheel_radius_m: float = 0.30
    rolling_resistance_coefficient: float = 0.015
    drag_area_m2: float = 0.30
    """CdA."""
    air_density_kg_m3: float = 1.2
    grade_rad: float = 0.0
    """Road grade as an angle, + uphill."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"{f.name}: {value} is not finite")
        positive = ("mass_kg", "wheel_radius_m", "front_wheel_radius_m")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name}: must be > 0")
        for name in ("rear_wheel_inertia_kgm2", "front_wheel_inertia_kgm2", "rolling_resistance_coefficient"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name}: must be >= 0")
        if self.drag_area_m2 < 0.0 or self.air_density_kg_m3 < 0.0:
            raise ValueError("drag_area_m2 and air_density_kg_m3: must be >= 0")
        if abs(self.grade_rad) >= 0.5 * math.pi:
            raise ValueError("grade_rad: must be within (-pi/2, pi/2)")

    @classmethod
    def from_values(cls, values: dict[str, Any]) -> VehicleParams:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"{unknown[0]}: not a vehicle parameter")
        return cls(**{k: float(v) for k, v in values.items()})

    def values(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def inertia_at_hub_kgm2(self) -> float:
        """m r² + J_r + J_f (r / r_f)², kg·m²."""
        r = self.wheel_radius_m
        return (
            self.mass_kg * r * r
            + self.rear_wheel_inertia_kgm2
            + self.front_wheel_inertia_kgm2 * (r / self.front_wheel_radius_m) ** 2
        )

    @property
    def rolling_force_N(self) -> float:
        return self.rolling_resistance_coefficient * self.mass_kg * GRAVITY_M_S2 * math.cos(self.grade_rad)

    @property
    def grade_force_N(self) -> float:
        return self.mass_kg * GRAVITY_M_S2 * math.sin(self.grade_rad)

    def aero_force_N(self, speed_m_s: float) -> float:
        return 0.5 * self.air_density_kg_m3 * self.drag_area_m2 * speed_m_s * abs(speed_m_s)


class VehicleState(NamedTuple):
    """The vehicle after a step.  Energies are totals since the start, J."""

    hub_speed_rad_s: float
    speed_m_s: float
    distance_m: float
    """Signed distance travelled along the road."""
    hub_work_J: float
    rolling_loss_J: float
    aero_loss_J: float
    brake_loss_J: float
    grade_energy_J: float
    """Potential energy gained, m g (height change)."""
    kinetic_energy_J: float


class VehicleModel:
    """The motorcycle's longitudinal dynamics, stepped explicitly (see the module)."""

    def __init__(self, params: VehicleParams, hub_speed_rad_s: float = 0.0) -> None:
        self._p = params
        self._w = hub_speed_rad_s
        self._x = 0.0
        self._hub = self._roll = self._aero = self._brake = self._grade = 0.0
        self._last = self._state()

    @property
    def params(self) -> VehicleParams:
        return self._p

    @property
    def state(self) -> VehicleState:
        return self._last

    def set_params(self, params: VehicleParams) -> None:
        """New parameters between steps; the hub speed stays, so a new mass or
        wheel inertia changes the kinetic energy at once and the totals no
        longer close across the change (the later steps' increments do)."""
        self._p = params

    def _state(self) -> VehicleState:
        p = self._p
        return VehicleState(
            self._w,
            self._w * p.wheel_radius_m,
            self._x,
            self._hub,
            self._roll,
            self._aero,
            self._brake,
            self._grade,
            0.5 * p.inertia_at_hub_kgm2 * self._w * self._w,
        )

    def step(self, dt: float, hub_torque_Nm: float, brake_torque_Nm: float = 0.0) -> VehicleState:
        """Advance by dt (s) with the hub torque (N*m) and the rear brake's
        torque (N*m, >= 0, against the motion)."""
        if brake_torque_Nm < 0.0:
            raise ValueError("brake_torque_Nm must be >= 0")
        p = self._p
        r = p.wheel_radius_m
        w = self._w
        friction = r * p.rolling_force_N + brake_torque_Nm
        drive = hub_torque_Nm - r * p.grade_force_N
        if dt <= 0.0:
            return self._last
        if w == 0.0:
            if abs(drive) <= friction:
                # Static friction holds it: no motion, no work.
                self._last = self._state()
                return self._last
            direction = 1.0 if drive > 0.0 else -1.0
        else:
            direction = 1.0 if w > 0.0 else -1.0
        aero = r * p.aero_force_N(r * w)
        net = drive - direction * friction - aero
        j = p.inertia_at_hub_kgm2
        w_new = w + dt * net / j
        span = dt
        if w != 0.0 and w_new * direction < 0.0:
            # Through zero within the step: it stops there (friction cannot reverse it).
            span = dt * w / (w - w_new)
            w_new = 0.0
        mean = 0.5 * (w + w_new)
        travel = mean * span  # rad of the hub
        self._hub += hub_torque_Nm * travel
        self._roll += r * p.rolling_force_N * abs(travel)
        self._brake += brake_torque_Nm * abs(travel)
        self._aero += aero * travel
        self._grade += r * p.grade_force_N * travel
        self._x += r * travel
        self._w = w_new
        self._last = self._state()
        return self._last
