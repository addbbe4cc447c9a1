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
the slack torque floor.  They are written once, in :mod:`.continuation`;
:meth:`ChainModel.evaluate` applies them to one operating point and
:meth:`ChainModel.evaluate_array` to arrays of them.

``tight_tension_N`` is the loaded span and ``slack_tension_N`` the unloaded
one, whichever strand that is; ``tension_efficiency`` is eq. 3's
(T_t - T_s) / T_ideal, which exceeds 1 when the wheel drives.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple, cast

import numpy as np
import numpy.typing as npt

from . import geometry
from .continuation import (
    ARRAY,
    BACK_DRIVEN,
    DRIVEN_TEETH_OUTSIDE,
    DRIVING_TEETH_OUTSIDE,
    EFFICIENCY_CEILING,
    EFFICIENCY_FLOOR,
    EXTRAPOLATED_MASK,
    LIMITED_MASK,
    LOSS_SHARE_LIMITED,
    LOW_POWER_BLEND,
    MAP_EDGE,
    REVERSE,
    SCALAR,
    SLACK_TORQUE_FLOOR,
    SPEED_ABOVE_ENVELOPE,
    TORQUE_BELOW_ENVELOPE,
    held_torque,
    limited_efficiency,
    loss_share,
    low_power_blend,
    power_direction,
    slack_torque,
)
from .efficiency import (
    efficiency_offset_percent,
    efficiency_percent,
    reduced_tension_efficiency_coefficients,
    teeth_angle_difference_rad,
    tension_efficiency_coefficients,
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

# The flags are the model's public vocabulary; they live with the rules that set them.
__all__ = [
    "BACK_DRIVEN",
    "DRIVEN_TEETH_OUTSIDE",
    "DRIVING_TEETH_OUTSIDE",
    "EFFICIENCY_CEILING",
    "EFFICIENCY_FLOOR",
    "EXTRAPOLATED_MASK",
    "LIMITED_MASK",
    "LOSS_SHARE_LIMITED",
    "LOW_POWER_BLEND",
    "MAP_EDGE",
    "REVERSE",
    "SLACK_TORQUE_FLOOR",
    "SPEED_ABOVE_ENVELOPE",
    "TORQUE_BELOW_ENVELOPE",
    "ChainArrays",
    "ChainModel",
    "ChainResult",
    "NoteTable",
    "friction_torque_Nm_array",
    "load_efficiency_map",
    "note_table",
    "notes_for",
    "tabulate_efficiency",
]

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

    @property
    def span_tensions(self) -> tuple[float, float]:
        """(upper, lower) span tensions, N: the upper span is the tight one
        when the driving torque is forward (torque_Nm >= 0), the lower one
        under engine braking, whichever way the chain runs."""
        if self.torque_Nm >= 0.0:
            return self.tight_tension_N, self.slack_tension_N
        return self.slack_tension_N, self.tight_tension_N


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
        # From |P| as the float path has it: back-driven the input is |P| + loss.
        forward = (self.flags & BACK_DRIVEN) == 0
        power: FloatArray = np.abs(self.speed_rad_s * self.torque_Nm) - forward * self.loss_power_W
        return power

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
    def span_tensions(self) -> tuple[FloatArray, FloatArray]:
        """(upper, lower) span tensions, N, point by point as
        :attr:`ChainResult.span_tensions`."""
        tight, slack = self.tight_tension_N, self.slack_tension_N
        forward = self.torque_Nm >= 0.0
        return np.where(forward, tight, slack), np.where(forward, slack, tight)

    @property
    def extrapolated(self) -> npt.NDArray[np.bool_]:
        mask: npt.NDArray[np.bool_] = (self.flags & EXTRAPOLATED_MASK) != 0
        return mask

    @property
    def limited(self) -> npt.NDArray[np.bool_]:
        mask: npt.NDArray[np.bool_] = (self.flags & LIMITED_MASK) != 0
        return mask


_COMPUTED_FLOATS = 7  # efficiency .. driving_loss_power_W
_new_result = tuple.__new__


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
        self._efficiency_terms(params, efficiency_map)

        ts = params.slack_tension
        self._ts_n = ts.n
        # A Python float: numpy's scalar arithmetic would double the step's cost.
        self._ts_a = float(slack_speed_coefficient(ts.a, n1))
        self._ts_b = ts.b
        self._ts_c = ts.c
        self._ts_teeth = n1 - ts.d
        self._continuation_terms(params)

    def _efficiency_terms(self, params: ChainParams, efficiency_map: EfficiencyMap | None) -> None:
        """The teeth terms of eq. 8 (or the map and its shift) and k1, k2 of eq. 11."""
        n1, n2 = params.driving_teeth, params.driven_teeth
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

    def _continuation_terms(self, params: ChainParams) -> None:
        """The envelope, the continuation's limits, the input limits and the
        flags that depend on the teeth alone."""
        n1, n2 = params.driving_teeth, params.driven_teeth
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
        self.chordal_ripple = params.model.chordal_ripple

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

    def _map_efficiency(self, speed: float, torque: float, flags: int) -> tuple[float, int]:
        """The shifted map's efficiency as a fraction at a positive torque, and
        MAP_EDGE added to ``flags`` outside its grid."""
        efficiency_map = cast(EfficiencyMap, self.efficiency_map)
        if not efficiency_map.contains(speed, torque):
            flags |= MAP_EDGE
        return efficiency_map.efficiency_at(speed, torque) + self._map_shift, flags

    def _bare_efficiency_array(self, speed: FloatArray, torque: FloatArray) -> FloatArray:
        """Eq. 8 (or the shifted map) as a fraction at positive torques."""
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
        """The drive at one operating point, the scalar fast path: finite inputs
        (see :meth:`input_error`), the continuation's rules in their order."""
        # Rule 6 (power direction) begins here: the equations see magnitudes,
        # +0.0 for either zero (0.0 - x), as numpy's abs gives them.
        speed = speed_rad_s if speed_rad_s > 0.0 else 0.0 - speed_rad_s
        torque = torque_Nm if torque_Nm > 0.0 else 0.0 - torque_Nm
        flags = self.static_flags if speed_rad_s >= 0.0 else self.static_flags | REVERSE
        if speed > self.speed_max_rad_s:
            flags |= SPEED_ABOVE_ENVELOPE
        held, flags = held_torque(SCALAR, torque, self.torque_min_Nm, flags)
        # Rule 1, eq. 8 (or the shifted map), then rule 3.
        if self.efficiency_map is None:
            bare = efficiency_percent(self._eta_offset, self._m1, self._m2, held, speed) * 0.01
        else:
            bare, flags = self._map_efficiency(speed, held, flags)
        efficiency, flags = limited_efficiency(SCALAR, bare, self.efficiency_min, self.efficiency_max, flags)
        loss_fraction = 1.0 - efficiency
        share, flags = loss_share(SCALAR, self.k1, self.k2, efficiency, loss_fraction, flags)
        power = speed_rad_s * torque_Nm
        power_magnitude = power if power > 0.0 else 0.0 - power
        loss_fraction, flags = low_power_blend(
            SCALAR, loss_fraction, power_magnitude, self.power_threshold_W, self._inv_power_threshold, flags
        )
        transmitted = 1.0 - loss_fraction
        torque_factor, tension_efficiency, lost, driving_lost, back_driven = power_direction(
            SCALAR, power, power_magnitude, loss_fraction, transmitted, share
        )
        if back_driven:
            flags |= BACK_DRIVEN
        slack_torque_Nm, flags = slack_torque(SCALAR, torque, self.slack_torque_floor_Nm, flags)
        slack = slack_tension_N(slack_torque_Nm, speed, self._ts_n, self._ts_a, self._ts_b, self._ts_c, self._ts_teeth)
        ideal = ideal_tension_N(torque, self.driving_pitch_radius_m)
        wheel_speed = speed * self.velocity_ratio
        # NamedTuple's own __new__ binds 18 parameters by name: an eighth of the step.
        return _new_result(
            ChainResult,
            (
                speed_rad_s,
                torque_Nm,
                transmitted,
                tension_efficiency,
                slack,
                tight_tension_N(slack, tension_efficiency, ideal),
                ideal,
                torque_factor * torque_Nm * self._inv_velocity_ratio,  # eq. 2 (and its mirror when back-driven)
                speed_rad_s * self.velocity_ratio,
                power_magnitude + lost if back_driven else power_magnitude,
                power_magnitude if back_driven else power_magnitude - lost,
                lost,
                driving_lost,
                lost - driving_lost,
                # Eq. 5, 6, zero at zero speed (5e-324 rad/s makes a wheel speed of 0).
                driving_lost / speed if speed > 0.0 else 0.0,
                (lost - driving_lost) / wheel_speed if wheel_speed > 0.0 else 0.0,
                flags,
                self.note_table,
            ),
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
        # temporaries then cost a fraction of what whole-array ones cost.  At
        # 32768 points a block's calls, and the continuation's tests of
        # whether a step acts, cost little per point.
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
        """:meth:`evaluate` on one block of arrays, written into ``out`` and
        ``flags``, which the rules update in place."""
        o_eff, o_eta_t, o_slack, o_wheel, o_in, o_loss, o_drv = out
        u16 = np.uint16
        flags[...] = self.static_flags
        # Rule 6 (power direction) begins here: the equations see magnitudes.
        speed = np.abs(s)
        torque = np.abs(t)
        flags |= (s < 0.0) * u16(REVERSE)
        flags |= (speed > self.speed_max_rad_s) * u16(SPEED_ABOVE_ENVELOPE)
        held, _ = held_torque(ARRAY, torque, self.torque_min_Nm, flags)
        if self.efficiency_map is not None:
            flags |= ~self.efficiency_map.inside_array(speed, held) * u16(MAP_EDGE)
        # Rule 1, eq. 8 (or the shifted map), then rule 3.
        bare = self._bare_efficiency_array(speed, held)
        efficiency, _ = limited_efficiency(ARRAY, bare, self.efficiency_min, self.efficiency_max, flags)
        loss_fraction = 1.0 - efficiency
        share, _ = loss_share(ARRAY, self.k1, self.k2, efficiency, loss_fraction, flags)
        power = s * t
        power_magnitude = np.abs(power)
        loss_fraction, _ = low_power_blend(
            ARRAY, loss_fraction, power_magnitude, self.power_threshold_W, self._inv_power_threshold, flags
        )
        transmitted = np.subtract(1.0, loss_fraction, out=o_eff)
        torque_factor, o_eta_t[...], o_loss[...], o_drv[...], back_driven = power_direction(
            ARRAY, power, power_magnitude, loss_fraction, transmitted, share
        )
        flags |= back_driven * u16(BACK_DRIVEN)
        slack_torque_Nm, _ = slack_torque(ARRAY, torque, self.slack_torque_floor_Nm, flags)
        o_slack[...] = slack_tension_N(
            slack_torque_Nm, speed, self._ts_n, self._ts_a, self._ts_b, self._ts_c, self._ts_teeth
        )
        np.multiply(torque_factor * t, self._inv_velocity_ratio, out=o_wheel)  # eq. 2 (and its mirror when back-driven)
        np.add(power_magnitude, back_driven * o_loss, out=o_in)


_BLOCK = 32768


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
