"""The chain as a compliant two-port between an engine model and a vehicle
model (the coupled causality).

The engine model gives the driving-sprocket speed w_p, the vehicle model
the hub speed w_w; the drive integrates the chain's stretch and returns the
torque on each side.  Signs are REP-103's: positive rotation drives the vehicle
forward, a positive chain force drives the wheel.

- Stretch x (m) = integral of (r_p w_p - r_c w_c), with the kinematic radii
  r = N p / (2 pi), so that r_p / r_c is the ratio exactly.  Within the lash
  s, |x| <= s/2, no span is taut and the chain carries nothing.
- Elastic force k (|x| - s/2) sgn x outside the lash; damping c dx/dt while
  a span is taut.
- The torque the chain takes from the driving sprocket follows from the
  chain force F through the paper's eq. 3-4 with kinematic radii:
  F r_p = eta_T(w_p, C_p) C_p, solved by a fixed point from the last step.
  The paper's model at (w_p, C_p) then gives eta_T, the tensions and the
  losses, and the driven sprocket receives its wheel torque, so a steady
  state equals the kinematic mode at the same w_p and C_p.
- A cush drive between rear sprocket and hub is not modelled yet: the rear
  sprocket turns with the hub (w_c = w_w) and the hub torque is the model's
  wheel torque.

Integration: the speeds are prescribed over a step, so the stretch is
integrated exactly; the torques go out at the end of the step (see
``CoupledDrive._chain_force``), so that the closed loop with explicit
engine and vehicle integrators is stable.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .model import ChainModel, ChainResult

SLACK, TAUT_FORWARD, TAUT_REVERSE = 0, 1, -1
LASH_STATES = {SLACK: "slack", TAUT_FORWARD: "taut forward", TAUT_REVERSE: "taut reverse"}


def kinematic_radius_m(teeth: int, pitch_m: float) -> float:
    """r = N p / (2 pi), m: one revolution moves N pitches of chain."""
    return teeth * pitch_m / (2.0 * math.pi)


def dead_band_energy_J(stiffness: float, gap: float, x: float) -> float:
    """Energy of a spring with a dead band of total width ``gap`` at
    deflection ``x``: k (|x| - gap/2)^2 / 2 outside the band, 0 inside."""
    over = abs(x) - 0.5 * gap
    return 0.5 * stiffness * over * over if over > 0.0 else 0.0


def dead_band_force(stiffness: float, gap: float, x: float) -> float:
    """The force of that spring, k (|x| - gap/2) sgn x outside the band."""
    over = abs(x) - 0.5 * gap
    return math.copysign(stiffness * over, x) if over > 0.0 else 0.0


class CoupledState(NamedTuple):
    """The drive after a step: torques and force at its end; energies
    cumulative, J."""

    load_torque_Nm: float
    """C_p, the torque the chain takes from the driving sprocket (the engine model subtracts it)."""
    hub_torque_Nm: float
    """The torque on the wheel hub (the vehicle model adds it)."""
    chain_force_N: float
    """F = T_t - T_s, positive when it drives the wheel."""
    stretch_m: float
    lash_state: int
    """TAUT_FORWARD, SLACK or TAUT_REVERSE at the end of the step."""
    stored_energy_J: float
    """The chain spring's energy."""
    energy_in_J: float
    """Work of the driving sprocket on the chain, sum of C_p w_p dt."""
    energy_out_J: float
    """Work on the hub, sum of M_h w_w dt."""
    energy_lost_driving_J: float
    energy_lost_driven_J: float
    energy_lost_damping_J: float
    """The chain's damping, sum of c v^2 dt while taut."""
    over_rated: bool
    """Whether the tight span exceeds the rated tensile load."""
    result: ChainResult
    """The paper's model at (w_p, C_p): efficiencies, T_t, T_s, losses."""


class CoupledDrive:
    """Steps the coupled drive for one model and one set of dynamic
    parameters; deterministic for a given input sequence."""

    def __init__(self, model: ChainModel) -> None:
        self.reset()
        self.set_model(model)

    def set_model(self, model: ChainModel) -> None:
        """A new model (a parameter change) between steps; the state stays.
        Its ``params.drive`` holds the chain's stiffness, damping, lash and
        rated load."""
        p = model.params
        if p.drive.cush_stiffness > 0.0:
            raise ValueError("drive.cush_stiffness: the coupled drive does not model a cush drive yet; set it to 0")
        self.model = model
        self.params = p.drive
        self.r_p = kinematic_radius_m(p.driving_teeth, p.pitch_m)
        self.r_c = kinematic_radius_m(p.driven_teeth, p.pitch_m)

    def reset(self) -> None:
        self.stretch_m = 0.0
        self.load_torque_Nm = 0.0
        self.energy_in_J = 0.0
        self.energy_out_J = 0.0
        self.energy_lost_driving_J = 0.0
        self.energy_lost_driven_J = 0.0
        self.energy_lost_damping_J = 0.0

    def stored_energy_J(self) -> float:
        q = self.params
        return dead_band_energy_J(q.chain_stiffness, q.lash, self.stretch_m)

    def step(self, dt_s: float, speed_rad_s: float, hub_speed_rad_s: float) -> CoupledState:
        """Advance by ``dt_s`` with w_p and w_w held over the step.  Raises
        ValueError for a negative or non-finite step or speed; the state is
        then unchanged."""
        if not (0.0 <= dt_s < math.inf):
            raise ValueError(f"time step {dt_s} s must be finite and non-negative")
        error = self.model.speed_error(speed_rad_s) or self.model.speed_error(hub_speed_rad_s)
        if error is not None:
            raise ValueError(error)
        q = self.params
        v = self.r_p * speed_rad_s - self.r_c * hub_speed_rad_s
        self.stretch_m += v * dt_s
        force = self._chain_force(self.stretch_m, v)
        if force != 0.0:
            self.energy_lost_damping_J += q.chain_damping * v * v * dt_s
        result = self._load(speed_rad_s, force)
        c_p, hub = self.load_torque_Nm, result.wheel_torque_Nm
        self.energy_in_J += c_p * speed_rad_s * dt_s
        self.energy_out_J += hub * hub_speed_rad_s * dt_s
        self.energy_lost_driving_J += (c_p - force * self.r_p) * speed_rad_s * dt_s
        self.energy_lost_driven_J += (force * self.r_c - hub) * hub_speed_rad_s * dt_s
        x, half = self.stretch_m, 0.5 * q.lash
        lash = TAUT_FORWARD if x > half else TAUT_REVERSE if x < -half else SLACK
        return CoupledState(
            c_p,
            hub,
            force,
            x,
            lash,
            self.stored_energy_J(),
            self.energy_in_J,
            self.energy_out_J,
            self.energy_lost_driving_J,
            self.energy_lost_driven_J,
            self.energy_lost_damping_J,
            result.tight_tension_N > q.rated_tensile_load,
            result,
        )

    def _chain_force(self, x: float, v: float) -> float:
        """Elastic plus damping force at stretch ``x`` moving at ``v``, N.

        The torques go out at the end of the step, where the stretch is
        already advanced with the speeds the models held over it: with an
        explicit engine or vehicle integrator that makes the coupled loop
        symplectic Euler, stable for a two-inertia frequency up to 2 / dt.
        (The step's mean force would close the energy books to rounding but
        make the same loop gain energy at every step.)"""
        q = self.params
        elastic = dead_band_force(q.chain_stiffness, q.lash, x)
        return elastic + (q.chain_damping * v if elastic != 0.0 else 0.0)

    def _load(self, w_p: float, force: float) -> ChainResult:
        """C_p from F r_p = eta_T(w_p, C_p) C_p (eq. 3-4 with kinematic
        radii) by a fixed point from the last step's C_p; the model there."""
        target = force * self.r_p
        c_p = self.load_torque_Nm if self.load_torque_Nm * target > 0.0 else target
        result = self.model.evaluate(w_p, c_p)
        for _ in range(8):
            new = target / result.tension_efficiency
            if abs(new - c_p) <= 1e-12 * max(abs(new), 1e-9):
                break
            c_p = new
            result = self.model.evaluate(w_p, c_p)
        self.load_torque_Nm = c_p
        return result
