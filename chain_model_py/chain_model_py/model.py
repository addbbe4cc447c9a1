"""The chain drive over its whole operating range: the paper's equations
inside the fitted envelope and a documented continuation outside it.

Inside the envelope (driving torque at least ``envelope.torque_min``, speed
0 to ``envelope.speed_max``, power flowing from engine to wheel) the results
are eq. 2-12 exactly, with two safeguards that act only where the bare
equations stop being physical (both reported in ``flags``): eta is kept in
[efficiency_min, efficiency_max] and eta_T between eta and 1, so that
neither sprocket gains energy.

The continuation is the eight rules of docs/model.md ("Outside the fitted
envelope"): held torque, efficiency limits, loss share, low-power blend,
power direction (LossyGear's rule when the wheel drives), loss split and
the slack torque floor.  :meth:`ChainModel.evaluate` takes them as numbered
steps; :meth:`ChainModel._evaluate_block` mirrors it on arrays.

``tight_tension_N`` is the loaded span and ``slack_tension_N`` the unloaded
one, whichever strand that is; ``tension_efficiency`` is eq. 3's
(T_t - T_s) / T_ideal, which exceeds 1 when the wheel drives.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from . import geometry
from .efficiency import (
    efficiency_offset_percent,
    efficiency_percent,
    reduced_tension_efficiency_coefficients,
    teeth_angle_difference_rad,
    tension_efficiency_coefficients,
    tension_loss,
)
from .efficiency_map import EfficiencyMap
from .parameters import ChainParams, Continuation, Envelope
from .specs import ParameterError
from .tension import (
    ideal_tension_N,
    slack_speed_coefficient,
    slack_tension_N,
    tight_tension_N,
)

FloatArray = npt.NDArray[np.float64]

# Flags: why a result is extrapolated (outside the fitted envelope) ...
DRIVING_TEETH_OUTSIDE = 1 << 0
DRIVEN_TEETH_OUTSIDE = 1 << 1
TORQUE_BELOW_ENVELOPE = 1 << 2
SPEED_ABOVE_ENVELOPE = 1 << 3
REVERSE = 1 << 4
BACK_DRIVEN = 1 << 5
MAP_EDGE = 1 << 6
# ... or limited (the continuation changed what the equations give).
SLACK_TORQUE_FLOOR = 1 << 7
EFFICIENCY_CEILING = 1 << 8
EFFICIENCY_FLOOR = 1 << 9
LOSS_SHARE_LIMITED = 1 << 10
LOW_POWER_BLEND = 1 << 11

EXTRAPOLATED_MASK = (1 << 7) - 1
LIMITED_MASK = ((1 << 12) - 1) & ~EXTRAPOLATED_MASK

NoteTable = tuple[tuple[int, str], ...]


def notes_for(flags: int, table: NoteTable) -> list[str]:
    """The sentences of ``table`` whose flag is set in ``flags``."""
    return [text for bit, text in table if flags & bit]


class ChainResult(NamedTuple):
    """The drive at one operating point.  Powers are magnitudes in W, torques
    and speeds carry their signs (REP-103: rad/s, N*m)."""

    speed_rad_s: float
    """Driving-sprocket speed w_p (input)."""
    torque_Nm: float
    """Driving-sprocket torque C_p (input)."""
    efficiency: float
    """Power out / power in, fraction (eq. 8 inside the envelope)."""
    tension_efficiency: float
    """(T_t - T_s) / T_ideal (eq. 3; eq. 11 inside the envelope)."""
    slack_tension_N: float
    """Tension of the unloaded span (eq. 12)."""
    tight_tension_N: float
    """Tension of the loaded span, T_s + eta_T T_ideal (eq. 3)."""
    ideal_tension_N: float
    """|C_p| / R_p (eq. 4)."""
    wheel_torque_Nm: float
    """Torque delivered at the driven sprocket C_c (eq. 2)."""
    wheel_speed_rad_s: float
    """Driven-sprocket speed w_c = tau w_p."""
    input_power_W: float
    """Power entering the drive (from the engine, or from the wheel when back-driven)."""
    output_power_W: float
    """Power leaving the drive."""
    loss_power_W: float
    """input_power_W - output_power_W, never negative."""
    driving_loss_power_W: float
    """Loss on the driving sprocket, C_Rp w_p (eq. 5)."""
    driven_loss_power_W: float
    """Loss on the driven sprocket, C_Rc w_c (eq. 6)."""
    driving_friction_torque_Nm: float
    """|C_Rp|, the driving sprocket's fictitious friction torque (eq. 5)."""
    driven_friction_torque_Nm: float
    """|C_Rc|, the driven sprocket's fictitious friction torque (eq. 6)."""
    flags: int
    """Bit set of the module's flag constants."""
    note_table: NoteTable
    """The model's sentences for each flag (see :attr:`notes`)."""

    @property
    def extrapolated(self) -> bool:
        """Whether the point lies outside the fitted envelope."""
        return bool(self.flags & EXTRAPOLATED_MASK)

    @property
    def limited(self) -> bool:
        """Whether the continuation changed what the bare equations give."""
        return bool(self.flags & LIMITED_MASK)

    @property
    def notes(self) -> list[str]:
        """Why the result is extrapolated or limited, one sentence each."""
        return notes_for(self.flags, self.note_table)


class ChainArrays(NamedTuple):
    """:class:`ChainResult` for many operating points.  The stored fields are
    what the model computes; the properties derive the rest on access."""

    speed_rad_s: FloatArray
    torque_Nm: FloatArray
    efficiency: FloatArray
    tension_efficiency: FloatArray
    slack_tension_N: FloatArray
    wheel_torque_Nm: FloatArray
    input_power_W: FloatArray
    loss_power_W: FloatArray
    driving_loss_power_W: FloatArray
    flags: npt.NDArray[np.uint16]
    velocity_ratio: float
    driving_pitch_radius_m: float

    @property
    def ideal_tension_N(self) -> FloatArray:
        return ideal_tension_N(np.abs(self.torque_Nm), self.driving_pitch_radius_m)

    @property
    def tight_tension_N(self) -> FloatArray:
        return tight_tension_N(self.slack_tension_N, self.tension_efficiency, self.ideal_tension_N)

    @property
    def wheel_speed_rad_s(self) -> FloatArray:
        return self.speed_rad_s * self.velocity_ratio

    @property
    def output_power_W(self) -> FloatArray:
        return self.input_power_W - self.loss_power_W

    @property
    def driven_loss_power_W(self) -> FloatArray:
        return self.loss_power_W - self.driving_loss_power_W

    @property
    def driving_friction_torque_Nm(self) -> FloatArray:
        return friction_torque_Nm_array(self.driving_loss_power_W, np.abs(self.speed_rad_s))

    @property
    def driven_friction_torque_Nm(self) -> FloatArray:
        return friction_torque_Nm_array(self.driven_loss_power_W, np.abs(self.wheel_speed_rad_s))

    @property
    def extrapolated(self) -> npt.NDArray[np.bool_]:
        mask: npt.NDArray[np.bool_] = (self.flags & EXTRAPOLATED_MASK) != 0
        return mask

    @property
    def limited(self) -> npt.NDArray[np.bool_]:
        mask: npt.NDArray[np.bool_] = (self.flags & LIMITED_MASK) != 0
        return mask


_COMPUTED_FLOATS = 7  # efficiency .. driving_loss_power_W


def friction_torque_Nm_array(loss_power_W: FloatArray, speed_rad_s: FloatArray) -> FloatArray:
    """A sprocket's fictitious friction torque, its loss over its speed
    (eq. 5, 6); zero at standstill, where the low-power blend has made the
    losses zero too."""
    return np.divide(loss_power_W, speed_rad_s, out=np.zeros_like(loss_power_W), where=speed_rad_s > 0.0)


def _input_error(quantity: str, value: float, unit: str, limit_name: str, limit: float) -> str | None:
    if not math.isfinite(value):
        return f"{quantity} {value} is not finite"
    if abs(value) > limit:
        return f"{quantity} {value:g} {unit} exceeds {limit_name} ({limit:g})"
    return None


def note_table(n1: int, n2: int, envelope: Envelope, continuation: Continuation) -> NoteTable:
    """The sentence that goes with each flag, for one parameter set."""
    e, c = envelope, continuation
    return (
        (
            DRIVING_TEETH_OUTSIDE,
            f"driving sprocket of {n1} teeth is outside the fitted {e.driving_teeth_min}-{e.driving_teeth_max}: "
            "equations extrapolated",
        ),
        (
            DRIVEN_TEETH_OUTSIDE,
            f"driven sprocket of {n2} teeth is outside the fitted {e.driven_teeth_min}-{e.driven_teeth_max}: "
            "equations extrapolated",
        ),
        (
            TORQUE_BELOW_ENVELOPE,
            f"torque below the fitted {e.torque_min:g} N*m: efficiency held at its {e.torque_min:g} N*m value",
        ),
        (SPEED_ABOVE_ENVELOPE, f"speed above the fitted {e.speed_max:g} rad/s: equations extrapolated"),
        (REVERSE, "reverse rotation: equations applied to the speed's magnitude"),
        (BACK_DRIVEN, "wheel drives the engine: efficiency applied on the engine side"),
        (MAP_EDGE, "outside the efficiency map's grid: map held at its edge"),
        (
            SLACK_TORQUE_FLOOR,
            f"torque below {c.slack_torque_floor:g} N*m: slack tension evaluated at {c.slack_torque_floor:g} N*m",
        ),
        (EFFICIENCY_CEILING, f"efficiency limited to {c.efficiency_max:g}"),
        (EFFICIENCY_FLOOR, f"efficiency limited to {c.efficiency_min:g}"),
        (
            LOSS_SHARE_LIMITED,
            "tension efficiency limited to lie between the efficiency and 1, so that neither sprocket gains energy",
        ),
        (LOW_POWER_BLEND, f"transmitted power below {c.power_threshold:g} W: losses blended towards zero"),
    )


class ChainModel:
    """The drive for one parameter set.  Everything that depends only on the
    parameters (radii, ratio, the teeth terms of eq. 8, k1 and k2, the teeth
    factor of eq. 12) is computed once here, so a model is immutable and
    cheap to evaluate; a parameter change builds a new model."""

    def __init__(self, params: ChainParams, efficiency_map: EfficiencyMap | None = None) -> None:
        self.params = params
        n1, n2, pitch = params.driving_teeth, params.driven_teeth, params.pitch_m
        self.driving_teeth = n1
        self.driven_teeth = n2
        self.driving_pitch_radius_m = geometry.pitch_radius_m(n1, pitch)
        self.driven_pitch_radius_m = geometry.pitch_radius_m(n2, pitch)
        self.center_distance_m = geometry.center_distance_m(params.chain_links, n1, n2, pitch)
        self.velocity_ratio = geometry.velocity_ratio(n1, n2)
        self._inv_velocity_ratio = 1.0 / self.velocity_ratio

        n1_ref, n2_ref = params.reference_driving_teeth, params.reference_driven_teeth
        eff, options = params.efficiency, params.model
        a1, a2 = (eff.a, eff.a) if options.teeth_coefficient_form == "shared" else (eff.a1, eff.a2)
        self._eta_offset = efficiency_offset_percent(eff.c, a1, a2, n1, n2, n1_ref, n2_ref)
        self._m1 = eff.m1
        self._m2 = eff.m2
        self.efficiency_map = efficiency_map
        if options.efficiency_source == "map":
            if efficiency_map is None:
                efficiency_map = self.efficiency_map = load_efficiency_map(params)
            # eq. 8's teeth terms shift the reference pair's map.
            self._map_shift = 0.01 * (
                a1 * teeth_angle_difference_rad(n1_ref, n1) + a2 * teeth_angle_difference_rad(n2_ref, n2)
            )
        else:
            self.efficiency_map = None
            self._map_shift = 0.0

        te = params.tension_efficiency
        if options.tension_efficiency_form == "reduced":
            self.k1, self.k2 = reduced_tension_efficiency_coefficients(te.c01, te.c1, te.c2, n1, n2)
        else:
            self.k1, self.k2 = tension_efficiency_coefficients(te.c01, te.c1, te.c2, te.c02, te.c3, te.c4, n1, n2)

        ts = params.slack_tension
        self._ts_n = ts.n
        # A Python float: numpy's scalar arithmetic would double the step's cost.
        self._ts_a = float(slack_speed_coefficient(ts.a, n1))
        self._ts_b = ts.b
        self._ts_c = ts.c
        self._ts_teeth = n1 - ts.d

        envelope, continuation = params.envelope, params.continuation
        self.torque_min_Nm = envelope.torque_min
        self.speed_max_rad_s = envelope.speed_max
        self.power_threshold_W = continuation.power_threshold
        self._inv_power_threshold = 1.0 / self.power_threshold_W
        self.efficiency_min = continuation.efficiency_min
        self.efficiency_max = continuation.efficiency_max
        self.slack_torque_floor_Nm = continuation.slack_torque_floor
        self.max_speed_rad_s = params.limits.max_speed
        self.max_torque_Nm = params.limits.max_torque
        self.chordal_ripple = options.chordal_ripple

        flags = 0
        if not envelope.driving_teeth_min <= n1 <= envelope.driving_teeth_max:
            flags |= DRIVING_TEETH_OUTSIDE
        if not envelope.driven_teeth_min <= n2 <= envelope.driven_teeth_max:
            flags |= DRIVEN_TEETH_OUTSIDE
        self.static_flags = flags
        self.note_table = note_table(n1, n2, envelope, continuation)

    def speed_error(self, speed_rad_s: float) -> str | None:
        """Why a driving-sprocket speed cannot be used (non-finite or absurd), or None."""
        return _input_error("speed", speed_rad_s, "rad/s", "limits.max_speed", self.max_speed_rad_s)

    def torque_error(self, torque_Nm: float) -> str | None:
        """Why a driving-sprocket torque cannot be used (non-finite or absurd), or None."""
        return _input_error("torque", torque_Nm, "N*m", "limits.max_torque", self.max_torque_Nm)

    def input_error(self, speed_rad_s: float, torque_Nm: float) -> str | None:
        """Why an input pair cannot be used, or None."""
        # The usual answer first, without the calls that word a refusal: this
        # runs at every step.  NaN fails every comparison, inf the limits.
        if abs(speed_rad_s) <= self.max_speed_rad_s and abs(torque_Nm) <= self.max_torque_Nm:
            return None
        return self.speed_error(speed_rad_s) or self.torque_error(torque_Nm)

    def _bare_efficiency(self, speed: float, torque: float) -> float:
        """Eq. 8 (or the shifted map) as a fraction at a positive torque."""
        if self.efficiency_map is None:
            return efficiency_percent(self._eta_offset, self._m1, self._m2, torque, speed) * 0.01
        return self.efficiency_map.efficiency_at(speed, torque) + self._map_shift

    def _bare_efficiency_array(self, speed: FloatArray, torque: FloatArray) -> FloatArray:
        """:meth:`_bare_efficiency` on arrays."""
        if self.efficiency_map is None:
            bare = efficiency_percent(self._eta_offset, self._m1, self._m2, torque, speed)
            bare *= 0.01
            return bare
        return self.efficiency_map.efficiency_array(speed, torque) + self._map_shift

    def fitted_efficiency_array(self, speed_rad_s: npt.ArrayLike, torque_Nm: npt.ArrayLike) -> FloatArray:
        """Steady efficiency by eq. 8 (or the map) with the torque held at the
        envelope's edge and the efficiency limits, before the power-direction
        rules and the low-power blend: what an efficiency map shows."""
        w = np.abs(np.asarray(speed_rad_s, dtype=np.float64))
        ce = np.maximum(np.abs(np.asarray(torque_Nm, dtype=np.float64)), self.torque_min_Nm)
        eta: FloatArray = np.clip(self._bare_efficiency_array(w, ce), self.efficiency_min, self.efficiency_max)
        return eta

    def evaluate(self, speed_rad_s: float, torque_Nm: float) -> ChainResult:
        """The drive at one operating point (the scalar fast path).

        Inputs must be finite (see :meth:`input_error`).  The steps are the
        continuation rules of docs/model.md, in order and by number;
        :meth:`_evaluate_block` mirrors them line for line on arrays.  They
        stay in one function: a call costs a tenth of the step's budget.
        """
        flags = self.static_flags
        # Rule 6 (power direction) begins here: the equations see magnitudes.
        speed = speed_rad_s if speed_rad_s >= 0.0 else -speed_rad_s
        torque = torque_Nm if torque_Nm >= 0.0 else -torque_Nm
        if speed_rad_s < 0.0:
            flags |= REVERSE
        if speed > self.speed_max_rad_s:
            flags |= SPEED_ABOVE_ENVELOPE
        # Rule 2, held torque: eq. 8 at no less than the envelope's torque.
        if torque < self.torque_min_Nm:
            held_torque = self.torque_min_Nm
            flags |= TORQUE_BELOW_ENVELOPE
        else:
            held_torque = torque
        if self.efficiency_map is not None and not self.efficiency_map.contains(speed, held_torque):
            flags |= MAP_EDGE
        # Rule 1: eq. 8 (or the map).  Rule 3, efficiency limits.
        efficiency = self._bare_efficiency(speed, held_torque)
        if efficiency > self.efficiency_max:
            efficiency = self.efficiency_max
            flags |= EFFICIENCY_CEILING
        elif efficiency < self.efficiency_min:
            efficiency = self.efficiency_min
            flags |= EFFICIENCY_FLOOR
        # Rule 4, loss share: the driving sprocket's (1 - eta_T) / (1 - eta) (eq. 9), in [0, 1].
        loss_fraction = 1.0 - efficiency
        share = tension_loss(self.k1, self.k2, efficiency) / loss_fraction
        if share < 0.0:
            share = 0.0
            flags |= LOSS_SHARE_LIMITED
        elif share > 1.0:
            share = 1.0
            flags |= LOSS_SHARE_LIMITED
        # Rule 5, low-power blend: the loss fraction goes to zero with a smoothstep.
        power = speed_rad_s * torque_Nm
        power_magnitude = power if power >= 0.0 else -power
        if power_magnitude < self.power_threshold_W:
            x = power_magnitude * self._inv_power_threshold
            loss_fraction *= x * x * (3.0 - 2.0 * x)
            flags |= LOW_POWER_BLEND
        transmitted = 1.0 - loss_fraction
        # Rule 6, power direction: back-driven, the efficiency applies on the engine side.
        if power >= 0.0:
            loss_per_input = loss_fraction
            torque_factor = transmitted
            tension_efficiency = 1.0 - share * loss_per_input
        else:
            flags |= BACK_DRIVEN
            loss_per_input = loss_fraction / transmitted
            torque_factor = 1.0 / transmitted
            tension_efficiency = 1.0 + share * loss_per_input
        # Rule 7, loss split: (1 - eta_T) : (eta_T - eta) between the sprockets (eq. 5, 6).
        lost = power_magnitude * loss_per_input
        driving_lost = share * lost
        # Rule 8, slack torque floor: eq. 12 at no less than the floor.
        if torque < self.slack_torque_floor_Nm:
            slack_torque = self.slack_torque_floor_Nm
            flags |= SLACK_TORQUE_FLOOR
        else:
            slack_torque = torque
        slack = slack_tension_N(slack_torque, speed, self._ts_n, self._ts_a, self._ts_b, self._ts_c, self._ts_teeth)
        ideal = ideal_tension_N(torque, self.driving_pitch_radius_m)
        return ChainResult(
            speed_rad_s,
            torque_Nm,
            transmitted,
            tension_efficiency,
            slack,
            tight_tension_N(slack, tension_efficiency, ideal),
            ideal,
            torque_factor * torque_Nm * self._inv_velocity_ratio,  # eq. 2 (and its mirror when back-driven)
            speed_rad_s * self.velocity_ratio,
            power_magnitude + lost if power < 0.0 else power_magnitude,
            power_magnitude if power < 0.0 else power_magnitude - lost,
            lost,
            driving_lost,
            lost - driving_lost,
            # Eq. 5, 6: each sprocket's loss over its own speed, zero where that
            # is zero (a speed of 5e-324 rad/s makes a wheel speed of 0), as
            # friction_torque_Nm_array.
            driving_lost / speed if speed > 0.0 else 0.0,
            (lost - driving_lost) / wheel_speed if (wheel_speed := speed * self.velocity_ratio) > 0.0 else 0.0,
            flags,
            self.note_table,
        )

    def evaluate_array(self, speed_rad_s: npt.ArrayLike, torque_Nm: npt.ArrayLike) -> ChainArrays:
        """The drive on arrays of operating points (broadcast together); the
        same numbers as :meth:`evaluate`, point by point."""
        s, t = np.broadcast_arrays(np.asarray(speed_rad_s, dtype=np.float64), np.asarray(torque_Nm, dtype=np.float64))
        shape = s.shape
        s = s.ravel()
        t = t.ravel()
        n = s.size
        out = [np.empty(n) for _ in range(_COMPUTED_FLOATS)]
        flags = np.empty(n, dtype=np.uint16)
        # Blocks that fit in cache, written straight into the outputs: numpy's
        # temporaries then cost a fraction of what whole-array ones cost.
        for start in range(0, n, _BLOCK):
            sl = slice(start, start + _BLOCK)
            self._evaluate_block(s[sl], t[sl], [a[sl] for a in out], flags[sl])
        eff, eta_t, slack, wheel, power_in, loss, drv_loss = (a.reshape(shape) for a in out)
        return ChainArrays(
            s.reshape(shape),
            t.reshape(shape),
            eff,
            eta_t,
            slack,
            wheel,
            power_in,
            loss,
            drv_loss,
            flags.reshape(shape),
            self.velocity_ratio,
            self.driving_pitch_radius_m,
        )

    def _evaluate_block(
        self, s: FloatArray, t: FloatArray, out: list[FloatArray], flags: npt.NDArray[np.uint16]
    ) -> None:
        """:meth:`evaluate`'s steps on arrays, line for line under the same
        names; the 0/1 masks blend instead of np.where, which is several
        times slower when the mask changes from point to point."""
        o_eff, o_eta_t, o_slack, o_wheel, o_in, o_loss, o_drv = out
        u16 = np.uint16
        flags[...] = self.static_flags
        # Rule 6 (power direction) begins here: the equations see magnitudes.
        speed = np.abs(s)
        torque = np.abs(t)
        flags |= (s < 0.0) * u16(REVERSE)
        flags |= (speed > self.speed_max_rad_s) * u16(SPEED_ABOVE_ENVELOPE)
        # Rule 2, held torque: eq. 8 at no less than the envelope's torque.
        held_torque = np.maximum(torque, self.torque_min_Nm)
        flags |= (torque < self.torque_min_Nm) * u16(TORQUE_BELOW_ENVELOPE)
        if self.efficiency_map is not None:
            flags |= ~self.efficiency_map.inside_array(speed, held_torque) * u16(MAP_EDGE)
        # Rule 1: eq. 8 (or the map).  Rule 3, efficiency limits.
        bare = self._bare_efficiency_array(speed, held_torque)
        efficiency = np.clip(bare, self.efficiency_min, self.efficiency_max)
        flags |= (bare > self.efficiency_max) * u16(EFFICIENCY_CEILING)
        flags |= (bare < self.efficiency_min) * u16(EFFICIENCY_FLOOR)
        loss_fraction = 1.0 - efficiency
        # Rule 4, loss share: the driving sprocket's (1 - eta_T) / (1 - eta) (eq. 9), in [0, 1].
        raw_share = tension_loss(self.k1, self.k2, efficiency) / loss_fraction
        share = np.clip(raw_share, 0.0, 1.0)
        flags |= (raw_share != share) * u16(LOSS_SHARE_LIMITED)
        # Rule 5, low-power blend: the loss fraction goes to zero with a smoothstep.
        power = s * t
        power_magnitude = np.abs(power)
        blend = power_magnitude < self.power_threshold_W
        # The blend touches few points; doing it on those alone saves passes.
        blend_at = np.flatnonzero(blend)
        if blend_at.size:
            x = power_magnitude[blend_at] * self._inv_power_threshold
            loss_fraction[blend_at] *= x * x * (3.0 - 2.0 * x)
        flags |= blend * u16(LOW_POWER_BLEND)
        transmitted = np.subtract(1.0, loss_fraction, out=o_eff)
        # Rule 6, power direction: back-driven, the efficiency applies on the engine side.
        back_driven = power < 0.0
        flags |= back_driven * u16(BACK_DRIVEN)
        back = back_driven.astype(np.float64)
        loss_per_input = loss_fraction * (1.0 + back * (1.0 / transmitted - 1.0))
        torque_factor = transmitted + back * (1.0 / transmitted - transmitted)
        # +share*loss back-driven, -share*loss driving; at zero power both are zero.
        np.add(1.0, np.copysign(share * loss_per_input, -power), out=o_eta_t)
        # Rule 7, loss split: (1 - eta_T) : (eta_T - eta) between the sprockets (eq. 5, 6).
        lost = np.multiply(power_magnitude, loss_per_input, out=o_loss)
        np.multiply(share, lost, out=o_drv)
        # Rule 8, slack torque floor: eq. 12 at no less than the floor.
        slack_torque = np.maximum(torque, self.slack_torque_floor_Nm)
        flags |= (torque < self.slack_torque_floor_Nm) * u16(SLACK_TORQUE_FLOOR)
        o_slack[...] = slack_tension_N(
            slack_torque, speed, self._ts_n, self._ts_a, self._ts_b, self._ts_c, self._ts_teeth
        )
        np.multiply(torque_factor * t, self._inv_velocity_ratio, out=o_wheel)  # eq. 2 (and its mirror when back-driven)
        np.add(power_magnitude, back * lost, out=o_in)


_BLOCK = 16384


def tabulate_efficiency(
    model: ChainModel, speeds_rad_s: tuple[float, ...], torques_Nm: tuple[float, ...]
) -> EfficiencyMap:
    """The model's :meth:`~ChainModel.fitted_efficiency_array` on a grid, as
    an efficiency map."""
    w, c = np.meshgrid(np.asarray(speeds_rad_s), np.asarray(torques_Nm), indexing="ij")
    eta = model.fitted_efficiency_array(w, c)
    return EfficiencyMap(tuple(speeds_rad_s), tuple(torques_Nm), tuple(tuple(float(e) for e in row) for row in eta))


def load_efficiency_map(params: ChainParams) -> EfficiencyMap:
    """The map named by ``model.efficiency_map_file``, relative paths taken
    from the parameter file's folder."""
    path = params.model.efficiency_map_file
    if params.base_dir and not os.path.isabs(path):
        path = os.path.join(params.base_dir, path)
    try:
        return EfficiencyMap.from_csv(path)
    except ValueError as exc:
        raise ParameterError("model.efficiency_map_file", str(exc), params.source) from None
