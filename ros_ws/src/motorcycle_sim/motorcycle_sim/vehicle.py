"""Longitudinal dynamics of a motorcycle, seen from the rear hub.  Plain
Python, no ROS.

Two bodies: the rear wheel, speed w (rad/s, the hub's), and the rest of the
motorcycle with its rider and the front wheel, speed v (m/s).  While the
rear tyre grips (v = r w, r its rolling radius) they are one body:

    (m r² + J_r + J_f (r / r_f)²) dw/dt = M_hub - r (F_roll + F_aero + m g sin(grade)) - M_brake

- M_hub: the torque on the hub from the chain (N*m, + drives forward);
- F_roll = C_rr m g cos(grade) and M_brake (the rear brake, N*m) act
  against the motion; F_aero = 1/2 rho CdA v |v|;
- the front wheel turns at v / r_f, so its inertia J_f appears at the rear
  hub as J_f (r / r_f)².

**Load transfer.**  Quasi-static pitch balance about the rear contact, the
inertial force, the aero drag and the grade's pull all at the CoG's height
h (drag acts at about that height on a tucked-in rider; the wheels' own
spin is left out of the pitch balance), the CoG b ahead of the rear contact
on a wheelbase w:

    N_f = (m g cos(grade) b - (m a + m g sin(grade) + F_aero) h) / w,   N_r = m g cos(grade) - N_f

with a = dv/dt.  **Wheelie**: N_f < 0 asks more than the front can give; the
model has no pitch degree of freedom, so it reports N_f = 0, N_r = m g
cos(grade), the ``wheelie`` flag and the time spent so (``wheelie_time_s``)
and keeps integrating the same longitudinal equation: holding the front
down is the rider's or the electronics' job (``electronics.py``).

**Traction.**  The rear tyre's force on the road, F_x = (M_hub - M_brake -
J_r dw/dt) / r while it grips, is at most mu N_r.  When the grip would
need more, the tyre slips (a Coulomb contact: no slip-ratio curve) and the
two bodies integrate apart, like the engine's clutch: the wheel on
J_r dw/dt = M_hub - M_brake - r F_x, the motorcycle on
(m + J_f / r_f²) dv/dt = F_x - F_roll - F_aero - m g sin(grade), with
F_x = mu N_r sgn(r w - v) and N_r from the load transfer at that a (one
linear equation); the slip loss F_x (r w - v) is booked.  Grip returns when
the slip speed r w - v reaches zero within a step: the step is split there.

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
mean speeds, which makes the books close to rounding: hub work = rolling +
aero + brake + grade (potential) energy + tyre slip + kinetic energy
change, kinetic energy 1/2 J_r w² + 1/2 (m + J_f / r_f²) v².

Default parameters: the Ducati Panigale V4 S (2018-2019) with a rider, the
maker's figures where published, estimates elsewhere (see
``VehicleParams`` and params/vehicle_sim.yaml).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

from .coulomb import sign
from .paramset import field_values, from_field_values

GRAVITY_M_S2 = 9.80665
"""Standard gravity."""


@dataclass(frozen=True)
class VehicleParams:
    """Validated vehicle parameters (SI units).

    Defaults: the Ducati Panigale V4 S (2018-2019) with a rider, the sources
    in params/vehicle_sim.yaml: 195 kg kerb (the maker's, 90 % fuel) plus an
    80 kg rider; the 200/60 ZR17 rear (0.336 m unloaded, 0.325 m rolling:
    an estimate of the loaded tyre) and 120/70 ZR17 front (0.30 m); the
    maker's 1469 mm wheelbase; wheel inertias with tyre, discs and sprocket
    0.8 (rear) and 0.6 kg·m² (front), the order of the values in
    motorcycle-dynamics texts (e.g. Cossalter, *Motorcycle Dynamics*) -
    estimates; the CoG with the rider tucked in 0.70 m high and 0.735 m
    ahead of the rear contact (an estimate: about half the weight on each
    wheel, a CoG height in the range such texts give for a sport motorcycle
    with its rider); tyre friction 1.2 (a sport tyre on dry asphalt, an
    estimate within the usual 1.0-1.3); C_rr 0.015 (typical 0.01-0.02);
    CdA 0.36 m² (an estimate: the top of the usual 0.30-0.40 m² for a
    superbike with a tucked rider, which the measured top speed calls
    for); air 1.2 kg/m³ (sea level, 20 °C); a flat road.
    """

    mass_kg: float = 275.0
    """Vehicle with rider."""
    wheel_radius_m: float = 0.325
    """Rear tyre's rolling radius."""
    rear_wheel_inertia_kgm2: float = 0.8
    front_wheel_inertia_kgm2: float = 0.6
    front_wheel_radius_m: float = 0.30
    rolling_resistance_coefficient: float = 0.015
    drag_area_m2: float = 0.36
    """CdA."""
    air_density_kg_m3: float = 1.2
    grade_rad: float = 0.0
    """Road grade as an angle, + uphill."""
    wheelbase_m: float = 1.469
    cog_height_m: float = 0.70
    """Height of the centre of gravity (vehicle and rider) above the road."""
    cog_ahead_of_rear_m: float = 0.735
    """Horizontal distance of the centre of gravity ahead of the rear contact, b."""
    tyre_friction_coefficient: float = 1.2
    """Rear tyre-road friction coefficient mu: the traction limit is mu N_r."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"{f.name}: {value} is not finite")
        positive = ("mass_kg", "wheel_radius_m", "front_wheel_radius_m", "wheelbase_m", "cog_height_m")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name}: must be > 0")
        for name in (
            "rear_wheel_inertia_kgm2",
            "front_wheel_inertia_kgm2",
            "rolling_resistance_coefficient",
            "tyre_friction_coefficient",
        ):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name}: must be >= 0")
        if self.drag_area_m2 < 0.0 or self.air_density_kg_m3 < 0.0:
            raise ValueError("drag_area_m2 and air_density_kg_m3: must be >= 0")
        if abs(self.grade_rad) >= 0.5 * math.pi:
            raise ValueError("grade_rad: must be within (-pi/2, pi/2)")
        if not 0.0 < self.cog_ahead_of_rear_m < self.wheelbase_m:
            raise ValueError("cog_ahead_of_rear_m: must be within (0, wheelbase_m)")
        # A slipping tyre's force grows with the load it transfers onto itself:
        # past mu h / w = (m + J_f / r_f²) / m no acceleration balances it.
        if self.tyre_friction_coefficient * self.cog_height_m * self.mass_kg >= self.wheelbase_m * self.body_mass_kg:
            raise ValueError(
                "tyre_friction_coefficient * cog_height_m / wheelbase_m: must be below 1 (plus the front wheel's "
                "inertia), or the tyre's traction would grow without bound with the load it transfers"
            )

    @classmethod
    def from_values(cls, values: dict[str, Any]) -> VehicleParams:
        return from_field_values(cls, values, "a vehicle parameter", float)

    def values(self) -> dict[str, Any]:
        return field_values(self)

    @property
    def body_mass_kg(self) -> float:
        """The motorcycle without its rear wheel's spin, at its speed v: m + J_f / r_f², kg."""
        return self.mass_kg + self.front_wheel_inertia_kgm2 / (self.front_wheel_radius_m * self.front_wheel_radius_m)

    @property
    def inertia_at_hub_kgm2(self) -> float:
        """m r² + J_r + J_f (r / r_f)², kg·m²."""
        r = self.wheel_radius_m
        return self.body_mass_kg * r * r + self.rear_wheel_inertia_kgm2

    @property
    def weight_N(self) -> float:
        """m g cos(grade): the sum of the two normal loads."""
        return self.mass_kg * GRAVITY_M_S2 * math.cos(self.grade_rad)

    @property
    def rolling_force_N(self) -> float:
        return self.rolling_resistance_coefficient * self.weight_N

    @property
    def grade_force_N(self) -> float:
        return self.mass_kg * GRAVITY_M_S2 * math.sin(self.grade_rad)

    def aero_force_N(self, speed_m_s: float) -> float:
        return 0.5 * self.air_density_kg_m3 * self.drag_area_m2 * speed_m_s * abs(speed_m_s)

    def front_load_N(self, acceleration_m_s2: float, speed_m_s: float) -> float:
        """N_f from the pitch balance about the rear contact, N; negative
        where the front would lift (the model then reports 0)."""
        pull = self.mass_kg * acceleration_m_s2 + self.grade_force_N + self.aero_force_N(speed_m_s)
        return (self.weight_N * self.cog_ahead_of_rear_m - pull * self.cog_height_m) / self.wheelbase_m

    def wheelie_acceleration_m_s2(self, speed_m_s: float) -> float:
        """The acceleration at which N_f reaches 0: g cos(grade) b / h less
        the grade's and the drag's pull, m/s²."""
        pull = self.grade_force_N + self.aero_force_N(speed_m_s)
        return (self.weight_N * self.cog_ahead_of_rear_m / self.cog_height_m - pull) / self.mass_kg


class VehicleState(NamedTuple):
    """The vehicle after a step.  Energies are totals since the start, J;
    the loads and the traction force are the step's."""

    hub_speed_rad_s: float
    """The rear wheel's speed."""
    speed_m_s: float
    """The vehicle's speed (r times the hub speed while the tyre grips)."""
    distance_m: float
    """Signed distance travelled along the road."""
    hub_work_J: float
    rolling_loss_J: float
    aero_loss_J: float
    brake_loss_J: float
    grade_energy_J: float
    """Potential energy gained, m g (height change)."""
    kinetic_energy_J: float
    front_load_N: float
    """N_f, >= 0 (0 in a wheelie)."""
    rear_load_N: float
    traction_force_N: float
    """The rear tyre's force on the vehicle along the road, F_x."""
    slip_speed_m_s: float
    """r w - v: 0 while the tyre grips."""
    slipping: bool
    wheelie: bool
    """The step's drive asked a negative front load."""
    wheelie_time_s: float
    """Time spent in a wheelie since the start."""
    slip_loss_J: float
    """Lost in the rear tyre's slip."""


class VehicleModel:
    """The motorcycle's longitudinal dynamics, stepped explicitly (see the module)."""

    def __init__(self, params: VehicleParams, hub_speed_rad_s: float = 0.0) -> None:
        self._p = params
        self._w = hub_speed_rad_s
        self._v = hub_speed_rad_s * params.wheel_radius_m
        self._x = 0.0
        self._hub = self._roll = self._aero = self._brake = self._grade = self._slip = 0.0
        self._gripping = True
        self._wheelie_time = 0.0
        self._loads = (params.front_load_N(0.0, self._v), 0.0)
        self._wheelie = False
        self._last = self._state()

    @property
    def params(self) -> VehicleParams:
        return self._p

    @property
    def state(self) -> VehicleState:
        return self._last

    def set_params(self, params: VehicleParams) -> None:
        """New parameters between steps; the speeds stay, so a new mass or
        wheel inertia changes the kinetic energy at once and the totals no
        longer close across the change (the later steps' increments do).  A
        new rolling radius takes the wheel's speed as it is: the tyre slips
        until the speeds meet again."""
        self._p = params
        if self._gripping and self._v != self._w * params.wheel_radius_m:
            self._gripping = False

    def _state(self) -> VehicleState:
        p = self._p
        n_f, f_x = self._loads
        return VehicleState(
            self._w,
            self._v,
            self._x,
            self._hub,
            self._roll,
            self._aero,
            self._brake,
            self._grade,
            0.5 * (p.rear_wheel_inertia_kgm2 * self._w * self._w + p.body_mass_kg * self._v * self._v),
            n_f,
            p.weight_N - n_f,
            f_x,
            self._w * p.wheel_radius_m - self._v,
            not self._gripping,
            self._wheelie,
            self._wheelie_time,
            self._slip,
        )

    def _record_loads(self, front_N: float, traction_N: float, dt: float) -> None:
        """The step's front load (clamped at 0: a wheelie, timed) and traction force."""
        self._wheelie = front_N < 0.0
        if self._wheelie:
            self._wheelie_time += dt
        self._loads = (max(front_N, 0.0), traction_N)

    def step(self, dt: float, hub_torque_Nm: float, brake_torque_Nm: float = 0.0) -> VehicleState:
        """Advance by dt (s) with the hub torque (N*m) and the rear brake's
        torque (N*m, >= 0, against the motion)."""
        if brake_torque_Nm < 0.0:
            raise ValueError("brake_torque_Nm must be >= 0")
        if dt <= 0.0:
            return self._last
        if self._gripping:
            self._step_gripping(dt, hub_torque_Nm, brake_torque_Nm, may_slip=True)
        else:
            self._step_slipping(dt, hub_torque_Nm, brake_torque_Nm, sign(self._w * self._p.wheel_radius_m - self._v))
        self._last = self._state()
        return self._last

    def _step_gripping(self, dt: float, hub: float, brake: float, *, may_slip: bool) -> None:
        """A step with the tyre gripping, one body at the hub; unless the grip
        it needs is more than mu N_r (and ``may_slip``), then a slipping step."""
        p = self._p
        r = p.wheel_radius_m
        w = self._w
        friction = r * p.rolling_force_N + brake
        drive = hub - r * p.grade_force_N
        if w == 0.0:
            if abs(drive) <= friction:
                # Static friction holds it: no motion, no work; the tyre holds the hub's torque.
                self._record_loads(p.front_load_N(0.0, 0.0), hub / r, dt)
                return
            direction = 1.0 if drive > 0.0 else -1.0
        else:
            direction = 1.0 if w > 0.0 else -1.0
        aero = r * p.aero_force_N(r * w)
        net = drive - direction * friction - aero
        alpha = net / p.inertia_at_hub_kgm2
        traction = (hub - direction * brake - p.rear_wheel_inertia_kgm2 * alpha) / r
        front = p.front_load_N(r * alpha, r * w)
        if may_slip and abs(traction) > p.tyre_friction_coefficient * (p.weight_N - max(front, 0.0)):
            self._gripping = False
            self._step_slipping(dt, hub, brake, sign(traction))
            return
        w_new = w + dt * alpha
        span = dt
        if w != 0.0 and w_new * direction < 0.0:
            # Through zero within the step: it stops there (friction cannot reverse it).
            span = dt * w / (w - w_new)
            w_new = 0.0
        travel = 0.5 * (w + w_new) * span  # rad of the hub
        self._hub += hub * travel
        self._roll += r * p.rolling_force_N * abs(travel)
        self._brake += brake * abs(travel)
        self._aero += aero * travel
        self._grade += r * p.grade_force_N * travel
        self._x += r * travel
        self._w = w_new
        self._v = r * w_new
        self._record_loads(front, traction, dt)

    def _body_acceleration(self, sense: float, roll_sense: float) -> tuple[float, float, float]:
        """The slipping body's acceleration (m/s²), front load (N, negative
        in a wheelie) and traction force F_x = mu N_r ``sense`` (N), from the
        pitch balance and the body's equation solved together."""
        p = self._p
        v = self._v
        mu = p.tyre_friction_coefficient * sense
        weight, h, wb = p.weight_N, p.cog_height_m, p.wheelbase_m
        pull = p.grade_force_N + p.aero_force_N(v)
        resist = roll_sense * p.rolling_force_N + pull
        # N_r = (W (w - b) + (m a + pull) h) / w; m_b a = mu N_r - resist.
        acc = (mu * (weight * (wb - p.cog_ahead_of_rear_m) + pull * h) / wb - resist) / (
            p.body_mass_kg - mu * p.mass_kg * h / wb
        )
        front = p.front_load_N(acc, v)
        rear = weight - front
        if front < 0.0 or rear < 0.0:
            # One wheel off the ground: the other carries the whole weight (or none).
            rear = weight if front < 0.0 else 0.0
            acc = (mu * rear - resist) / p.body_mass_kg
        return acc, front, mu * rear

    def _step_slipping(self, dt: float, hub: float, brake: float, sense: float) -> None:
        """A step with the tyre slipping in ``sense`` (the sign of r w - v):
        the wheel and the body each on its own, friction mu N_r between; the
        grip returns where the slip speed reaches zero, and the rest of the
        step grips."""
        p = self._p
        r = p.wheel_radius_m
        w, v = self._w, self._v
        roll_sense = sign(v) if v != 0.0 else sense
        acc, front, traction = self._body_acceleration(sense, roll_sense)
        if v == 0.0 and acc * roll_sense < 0.0:
            acc = 0.0  # static friction holds the body: the tyre spins on the spot
        wheel_drive = hub - r * traction
        if w == 0.0 and abs(wheel_drive) <= brake:
            alpha = 0.0  # the brake holds the wheel: it skids
        else:
            alpha = (wheel_drive - (sign(w) if w != 0.0 else sign(wheel_drive)) * brake) / p.rear_wheel_inertia_kgm2
        slip, slip_rate = r * w - v, r * alpha - acc
        span = dt
        if slip * sense > 0.0 and (slip + dt * slip_rate) * sense <= 0.0:
            span = -slip / slip_rate  # the slip reaches zero: grip from here
        body_span = span
        v_new = v + span * acc
        if v != 0.0 and v_new * v < 0.0:
            body_span = span * v / (v - v_new)  # the body stops there and stays
            v_new = 0.0
        w_new = w + span * alpha
        wheel_span = span
        if brake > 0.0 and w != 0.0 and w_new * w < 0.0:
            wheel_span = span * w / (w - w_new)  # the brake stops the wheel there and holds it
            w_new = 0.0
        turn = 0.5 * (w + w_new) * wheel_span  # rad of the wheel
        travel = 0.5 * (v + v_new) * body_span  # m of the body
        aero = p.aero_force_N(v)
        self._hub += hub * turn
        self._brake += brake * abs(turn)
        self._roll += p.rolling_force_N * abs(travel)
        self._aero += aero * travel
        self._grade += p.grade_force_N * travel
        self._slip += traction * (r * turn - travel)
        self._x += travel
        self._w, self._v = w_new, v_new
        self._record_loads(front, traction, span)
        if w_new == 0.0 and v_new == 0.0:
            self._gripping = True  # both at rest: a skid ends there, the tyre holds
        elif span < dt:
            self._w = self._v / r
            self._gripping = True
            self._step_gripping(dt - span, hub, brake, may_slip=False)
