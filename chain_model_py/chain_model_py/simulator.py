"""Advance the drive in time: sprocket angles, chordal ripple, energy totals.

The model itself is static (eq. 2-12 describe steady running); what evolves
is the sprocket angles, which set the phase of the optional chordal ripple,
and the energy that has gone in, out and into losses on each sprocket.
Inputs are held over each step (zero-order hold), so the energy totals are
exactly the sum of power times step length and balance to rounding.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .geometry import chordal_ripple_factor
from .model import ChainModel, ChainResult

TWO_PI = 2.0 * math.pi


class ChainState(NamedTuple):
    """The simulator after a step.  Energies are cumulative, in J, >= 0."""

    time_s: float
    driving_angle_rad: float
    """Driving-sprocket angle, wrapped to [0, 2 pi)."""
    driven_angle_rad: float
    """Driven-sprocket angle, wrapped to [0, 2 pi)."""
    wheel_torque_Nm: float
    """Wheel torque, with the chordal ripple when enabled."""
    wheel_speed_rad_s: float
    """Wheel speed, with the chordal ripple when enabled."""
    energy_in_J: float
    energy_out_J: float
    energy_lost_driving_J: float
    energy_lost_driven_J: float
    result: ChainResult
    """The model's steady-state result for this step's inputs."""

    @property
    def energy_lost_J(self) -> float:
        """The chain's whole loss so far, J: both sprockets' (eq. 5, 6)."""
        return self.energy_lost_driving_J + self.energy_lost_driven_J


_new_state = tuple.__new__


class ChainSimulator:
    """Steps a :class:`ChainModel`; deterministic for a given input sequence.

    :meth:`set_model` swaps the model between steps (a parameter change)
    and keeps angles, time and energy totals.
    """

    def __init__(self, model: ChainModel) -> None:
        self.reset()
        self.set_model(model)

    def set_model(self, model: ChainModel) -> None:
        self.model = model

    def reset(self) -> None:
        """Back to time zero, angles zero, no energy."""
        self.time_s = 0.0
        self.driving_angle_rad = 0.0
        self.driven_angle_rad = 0.0
        self.energy_in_J = 0.0
        self.energy_out_J = 0.0
        self.energy_lost_driving_J = 0.0
        self.energy_lost_driven_J = 0.0

    def step(self, dt_s: float, speed_rad_s: float, torque_Nm: float) -> ChainState:
        """Advance by ``dt_s`` seconds with the inputs held over the step.

        Raises ValueError for a negative or non-finite step or unusable
        inputs (:meth:`ChainModel.input_error`); the state is then unchanged.
        """
        model = self.model
        if not (0.0 <= dt_s < math.inf):
            raise ValueError(f"time step {dt_s} s must be finite and non-negative")
        error = model.input_error(speed_rad_s, torque_Nm)
        if error is not None:
            raise ValueError(error)
        r = model.evaluate(speed_rad_s, torque_Nm)
        wheel_speed = r.wheel_speed_rad_s
        wheel_torque = r.wheel_torque_Nm
        if model.chordal_ripple:
            # The wheel follows the chain speed; the torque moves the other
            # way so that power is unchanged.
            ripple = chordal_ripple_factor(self.driving_angle_rad, model.driving_teeth)
            wheel_speed *= ripple
            wheel_torque /= ripple
        self.time_s += dt_s
        self.driving_angle_rad = (self.driving_angle_rad + speed_rad_s * dt_s) % TWO_PI
        self.driven_angle_rad = (self.driven_angle_rad + wheel_speed * dt_s) % TWO_PI
        self.energy_in_J += r.input_power_W * dt_s
        self.energy_out_J += r.output_power_W * dt_s
        self.energy_lost_driving_J += r.driving_loss_power_W * dt_s
        self.energy_lost_driven_J += r.driven_loss_power_W * dt_s
        # NamedTuple's own __new__ binds the fields by name: a twentieth of the step.
        return _new_state(
            ChainState,
            (
                self.time_s,
                self.driving_angle_rad,
                self.driven_angle_rad,
                wheel_torque,
                wheel_speed,
                self.energy_in_J,
                self.energy_out_J,
                self.energy_lost_driving_J,
                self.energy_lost_driven_J,
                r,
            ),
        )
