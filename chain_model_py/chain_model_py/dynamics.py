"""The coupled drive's linearised dynamics, for sizing a coupling: the
stiffness, natural frequencies and damping ratios of an engine inertia and
a vehicle inertia coupled by the chain (and a cush drive), the lash as
sprocket angles, and the largest step of an explicit closed loop.

Everything is taken to the rear hub: angles and speeds of the driven
sprocket, torques on it.  The linearisation is about a taut span (outside
the lash) and leaves out the paper's losses, which scale the torques on
the two sides by eta_T and eta, within a few percent of 1.

Symbols: k (N/m) and c (N*s/m) the loaded span's stiffness and damping,
k_h (N*m/rad) and c_h (N*m*s/rad) the cush drive's, J_c the rear sprocket's
inertia, r_p and r_c the kinematic radii (``geometry.kinematic_radius_m``),
J_E the engine inertia at the driving sprocket, J_V the vehicle inertia at
the hub.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .geometry import kinematic_radius_m
from .parameters import ChainParams, Drive


def stiffness_at_hub_Nm_per_rad(stiffness_N_per_m: float, radius_m: float) -> float:
    """k r^2, N*m/rad: a turn d(theta) of a sprocket of radius r moves the
    chain by r d(theta), whose force k r d(theta) acts at the lever r."""
    return stiffness_N_per_m * radius_m * radius_m


def damping_at_hub_Nms_per_rad(damping_Ns_per_m: float, radius_m: float) -> float:
    """c r^2, N*m*s/rad, by the same lever as the stiffness."""
    return damping_Ns_per_m * radius_m * radius_m


def series_stiffness_Nm_per_rad(first_Nm_per_rad: float, second_Nm_per_rad: float) -> float:
    """1 / (1/k_1 + 1/k_2), N*m/rad: two springs carrying the same torque."""
    return 1.0 / (1.0 / first_Nm_per_rad + 1.0 / second_Nm_per_rad)


def series_damping_Nms_per_rad(
    first_Nm_per_rad: float, first_Nms_per_rad: float, second_Nm_per_rad: float, second_Nms_per_rad: float
) -> float:
    """The damping of two spring-dampers (k_i parallel to c_i) in series,
    N*m*s/rad: c_eq = w_1^2 c_1 + w_2^2 c_2, with w_i = k_eq / k_i the share
    of the compliance, and of the deflection, of element i.

    Why squared: with light damping the springs split the deflection, so
    damper i moves at w_i times the total rate and dissipates c_i (w_i
    theta')^2, which c_eq theta'^2 must equal.  Exact when c_1/k_1 = c_2/k_2
    (the series is then a spring-damper of the same time constant); to first
    order in omega c_i / k_i otherwise."""
    k_eq = series_stiffness_Nm_per_rad(first_Nm_per_rad, second_Nm_per_rad)
    w_1, w_2 = k_eq / first_Nm_per_rad, k_eq / second_Nm_per_rad
    return w_1 * w_1 * first_Nms_per_rad + w_2 * w_2 * second_Nms_per_rad


def reflected_inertia_kg_m2(inertia_kg_m2: float, from_radius_m: float, to_radius_m: float) -> float:
    """J (r_to / r_from)^2, kg*m^2: the inertia on the sprocket of radius
    r_from as seen from the one of radius r_to, the same kinetic energy at
    the speed ratio r_from / r_to of the chain."""
    return inertia_kg_m2 * (to_radius_m / from_radius_m) ** 2


def equivalent_inertia_kg_m2(first_kg_m2: float, second_kg_m2: float) -> float:
    """1 / (1/J_1 + 1/J_2), kg*m^2: the reduced inertia of the relative motion."""
    return 1.0 / (1.0 / first_kg_m2 + 1.0 / second_kg_m2)


def two_inertia_frequency_rad_s(stiffness_Nm_per_rad: float, first_kg_m2: float, second_kg_m2: float) -> float:
    """omega_n = sqrt(k (1/J_1 + 1/J_2)), rad/s: two free inertias on a spring."""
    return math.sqrt(stiffness_Nm_per_rad * (1.0 / first_kg_m2 + 1.0 / second_kg_m2))


def local_mode_frequency_rad_s(first_Nm_per_rad: float, second_Nm_per_rad: float, inertia_kg_m2: float) -> float:
    """sqrt((k_1 + k_2) / J), rad/s: a light inertia between two springs whose
    far ends the heavy inertias hold still (the rear sprocket between chain
    and cush drive)."""
    return math.sqrt((first_Nm_per_rad + second_Nm_per_rad) / inertia_kg_m2)


def damping_ratio(damping_Nms_per_rad: float, stiffness_Nm_per_rad: float, inertia_kg_m2: float) -> float:
    """zeta = c / (2 sqrt(k J)), dimensionless: 1 is critical damping."""
    return damping_Nms_per_rad / (2.0 * math.sqrt(stiffness_Nm_per_rad * inertia_kg_m2))


MAX_SUBSTEPS = 32
"""Sub-steps of a cush-drive step at most: beyond, the step stays stable
and its books close, but the rear sprocket's ringing is no longer resolved."""
SUBSTEP_PHASE_RAD = 0.5
"""The local mode's phase per sub-step, rad: its frequency is then right
to 2 % (the implicit midpoint's error is (w h)^2 / 12)."""


def cush_substeps(local_mode_rad_s: float, dt_s: float) -> int:
    """The sub-steps of one coupled step of ``dt_s`` with a cush drive: at
    most SUBSTEP_PHASE_RAD of the rear sprocket's local mode each, 1 to
    MAX_SUBSTEPS."""
    return min(MAX_SUBSTEPS, max(1, math.ceil(local_mode_rad_s * dt_s / SUBSTEP_PHASE_RAD)))


def lash_angle_rad(lash_m: float, radius_m: float) -> float:
    """s / r, rad: the turn of one sprocket through the lash, the other held."""
    return lash_m / radius_m


def max_stable_step_s(frequency_rad_s: float, ratio: float) -> float:
    """The largest step of the explicit closed loop, s: h / omega_n with
    h = 2 (sqrt(1 + zeta^2) - zeta), which is 2 undamped.

    The coupled drive advances the stretch with the speeds held over the
    step and returns the force at the step's end (damping at the held
    speeds); explicit engine and vehicle integrators then make the relative
    motion x' = x + dt v, v' = v - dt (omega^2 x' + 2 zeta omega v), whose
    matrix has determinant 1 - 2 zeta h and trace 2 - h^2 - 2 zeta h at
    h = omega dt.  Its eigenvalues stay inside the unit circle while
    h^2 + 4 zeta h < 4 (and zeta h < 1, which that implies)."""
    # sqrt(1 + z^2) - z = 1 / (sqrt(1 + z^2) + z), without the cancellation at large z.
    return 2.0 / (frequency_rad_s * (math.hypot(1.0, ratio) + ratio))


def max_stable_stiffness_Nm_per_rad(inertia_kg_m2: float, damping_Nms_per_rad: float, step_s: float) -> float:
    """The largest stiffness k, N*m/rad, of a mode of inertia J and damping c
    whose explicit loop is stable at ``step_s``: the bound of
    :func:`max_stable_step_s`, h^2 + 4 zeta h < 4 with h = omega dt, where
    omega^2 = k / J and zeta omega = c / (2 J) does not depend on k, so
    k dt^2 / J + 2 c dt / J < 4.  Not positive when the damping alone makes
    the step unstable."""
    return (4.0 * inertia_kg_m2 - 2.0 * damping_Nms_per_rad * step_s) / (step_s * step_s)


@dataclass(frozen=True)
class StiffnessFix:
    """The largest stiffness of one element at which its mode is stable at
    the tick (its parameter's unit), or None when its damping alone is too
    much for the tick."""

    parameter: str
    """``drive.chain_stiffness`` (N/m) or ``drive.cush_stiffness`` (N*m/rad)."""
    max_stable_stiffness: float | None
    damping_parameter: str
    """The element's damping, ``drive.chain_damping`` or ``drive.cush_damping``."""


@dataclass(frozen=True)
class StepFix:
    """What makes an unstable tick stable: the lowest stable rate, Hz, or,
    at the given rate, the stiffness of every element whose mode is
    unstable there (all of them are needed)."""

    min_stable_rate_Hz: float
    stiffness: tuple[StiffnessFix, ...]


def _step_limits_s(
    omega_rad_s: float, zeta: float, vehicle_inertia_kg_m2: float, q: Drive
) -> tuple[float, float | None]:
    """The largest stable steps, s, of the chain-alone mode and of the
    vehicle on the cush drive (None without one)."""
    j_v = vehicle_inertia_kg_m2
    hub = (
        max_stable_step_s(math.sqrt(q.cush_stiffness / j_v), damping_ratio(q.cush_damping, q.cush_stiffness, j_v))
        if q.cush_stiffness > 0.0
        else None
    )
    return max_stable_step_s(omega_rad_s, zeta), hub


def step_fix(params: ChainParams, d: DriveDynamics) -> StepFix:
    """For the dynamics ``d`` of ``params``: the rate and the stiffnesses at
    which the explicit loop's step limits are met (see :func:`drive_dynamics`
    for the two modes)."""
    q = params.drive
    fixes = []
    chain_limit, hub_limit = _step_limits_s(d.natural_frequency_rad_s, d.damping_ratio, d.vehicle_inertia_kg_m2, q)
    if chain_limit <= d.tick_s:
        k_hub = max_stable_stiffness_Nm_per_rad(
            d.equivalent_inertia_kg_m2, d.chain_damping_at_hub_Nms_per_rad, d.tick_s
        )
        fixes.append(
            StiffnessFix(
                "drive.chain_stiffness",
                k_hub / d.driven_kinematic_radius_m**2 if k_hub > 0.0 else None,
                "drive.chain_damping",
            )
        )
    if hub_limit is not None and hub_limit <= d.tick_s:
        k_h = max_stable_stiffness_Nm_per_rad(d.vehicle_inertia_kg_m2, q.cush_damping, d.tick_s)
        fixes.append(StiffnessFix("drive.cush_stiffness", k_h if k_h > 0.0 else None, "drive.cush_damping"))
    return StepFix(1.0 / d.max_stable_step_s, tuple(fixes))


@dataclass(frozen=True)
class CushMode:
    """The drive with a cush drive: the slow two-inertia mode through chain
    and cush drive in series (J_c neglected) and the fast local mode of the
    rear sprocket between them."""

    cush_stiffness_Nm_per_rad: float
    cush_damping_Nms_per_rad: float
    series_stiffness_at_hub_Nm_per_rad: float
    series_damping_at_hub_Nms_per_rad: float
    natural_frequency_rad_s: float
    natural_frequency_Hz: float
    damping_ratio: float
    sprocket_inertia_kg_m2: float
    sprocket_frequency_rad_s: float
    sprocket_frequency_Hz: float
    sprocket_damping_ratio: float
    substeps: int
    """The coupled drive's sub-steps per tick (``cush_substeps``)."""


@dataclass(frozen=True)
class DriveDynamics:
    """The drive's linearised dynamics at the rear hub; the names carry the
    units (Nm_per_rad: N*m/rad, Nms_per_rad: N*m*s/rad)."""

    driving_teeth: int
    driven_teeth: int
    driving_kinematic_radius_m: float
    driven_kinematic_radius_m: float
    engine_inertia_kg_m2: float
    """J_E as given, at the driving sprocket."""
    engine_inertia_at_hub_kg_m2: float
    """J_E' = J_E (r_c / r_p)^2."""
    vehicle_inertia_kg_m2: float
    equivalent_inertia_kg_m2: float
    """J_eq = 1 / (1/J_E' + 1/J_V)."""
    chain_stiffness_at_hub_Nm_per_rad: float
    chain_damping_at_hub_Nms_per_rad: float
    natural_frequency_rad_s: float
    """The two-inertia mode through the chain alone (no cush drive, or a rigid one)."""
    natural_frequency_Hz: float
    damping_ratio: float
    cush: CushMode | None
    """None without a cush drive (drive.cush_stiffness 0)."""
    driving_lash_angle_rad: float
    driven_lash_angle_rad: float
    tick_s: float
    max_stable_step_s: float
    """The explicit loop's largest stable step (see :func:`drive_dynamics`)."""
    step_limit_mode: str
    """The mode that sets it: 'chain' or 'vehicle on cush drive'."""
    tick_is_stable: bool
    steps_per_period: float
    """2 pi / (omega_n tick) of the chain-alone mode."""


def drive_dynamics(
    params: ChainParams, engine_inertia_kg_m2: float, vehicle_inertia_kg_m2: float, rate_Hz: float
) -> DriveDynamics:
    """The linearised dynamics of ``params``' sprockets and ``drive.*``
    between J_E at the driving sprocket and J_V at the hub, and the step
    limit against a tick of 1 / ``rate_Hz``.

    The step limit is that of the stiffest mode an explicit integrator can
    meet.  Without a cush drive that is the chain's two-inertia mode.  With
    one, the rear sprocket lies between two limits.  When its local mode is
    far above the tick's Nyquist rate pi / tick, it follows
    quasi-statically and the loop sees the series, never stiffer than the
    chain alone.  When far below, J_c stands still at that rate: the engine
    sees the chain against J_E' (softer than the chain's mode) and the
    vehicle sees the cush drive, sqrt(k_h / J_V).  So the limit is the
    smaller of the chain mode's and that one's: a bound, not checked
    against the cush drive's integration in ``coupled``.  Raises ValueError
    for an inertia or rate that is not finite and positive."""
    for name, value in (("engine inertia", engine_inertia_kg_m2), ("vehicle inertia", vehicle_inertia_kg_m2)):
        if not 0.0 < value < math.inf:
            raise ValueError(f"{name} {value} kg*m^2 must be finite and positive")
    if not 0.0 < rate_Hz < math.inf:
        raise ValueError(f"rate {rate_Hz} Hz must be finite and positive")
    q = params.drive
    r_p = kinematic_radius_m(params.driving_teeth, params.pitch_m)
    r_c = kinematic_radius_m(params.driven_teeth, params.pitch_m)
    j_e = reflected_inertia_kg_m2(engine_inertia_kg_m2, r_p, r_c)
    j_v = vehicle_inertia_kg_m2
    j_eq = equivalent_inertia_kg_m2(j_e, j_v)
    k_chain = stiffness_at_hub_Nm_per_rad(q.chain_stiffness, r_c)
    c_chain = damping_at_hub_Nms_per_rad(q.chain_damping, r_c)
    omega = two_inertia_frequency_rad_s(k_chain, j_e, j_v)
    zeta = damping_ratio(c_chain, k_chain, j_eq)
    tick = 1.0 / rate_Hz
    cush = _cush_mode(q, k_chain, c_chain, j_e, j_v, j_eq, tick) if q.cush_stiffness > 0.0 else None
    limit, limit_mode = _step_limit(omega, zeta, j_v, q)
    return DriveDynamics(
        driving_teeth=params.driving_teeth,
        driven_teeth=params.driven_teeth,
        driving_kinematic_radius_m=r_p,
        driven_kinematic_radius_m=r_c,
        engine_inertia_kg_m2=engine_inertia_kg_m2,
        engine_inertia_at_hub_kg_m2=j_e,
        vehicle_inertia_kg_m2=j_v,
        equivalent_inertia_kg_m2=j_eq,
        chain_stiffness_at_hub_Nm_per_rad=k_chain,
        chain_damping_at_hub_Nms_per_rad=c_chain,
        natural_frequency_rad_s=omega,
        natural_frequency_Hz=omega / (2.0 * math.pi),
        damping_ratio=zeta,
        cush=cush,
        driving_lash_angle_rad=lash_angle_rad(q.lash, r_p),
        driven_lash_angle_rad=lash_angle_rad(q.lash, r_c),
        tick_s=tick,
        max_stable_step_s=limit,
        step_limit_mode=limit_mode,
        tick_is_stable=tick < limit,
        steps_per_period=2.0 * math.pi / (omega * tick),
    )


def _cush_mode(
    q: Drive, k_chain: float, c_chain: float, j_e: float, j_v: float, j_eq: float, tick_s: float
) -> CushMode:
    """The slow and the local mode of a drive with a cush drive, from the
    chain's stiffness and damping at the hub (N*m/rad, N*m*s/rad), the
    engine's inertia there, the vehicle's and their equivalent (kg*m^2)."""
    k_eq = series_stiffness_Nm_per_rad(k_chain, q.cush_stiffness)
    c_eq = series_damping_Nms_per_rad(k_chain, c_chain, q.cush_stiffness, q.cush_damping)
    omega_slow = two_inertia_frequency_rad_s(k_eq, j_e, j_v)
    omega_fast = local_mode_frequency_rad_s(k_chain, q.cush_stiffness, q.sprocket_inertia)
    return CushMode(
        cush_stiffness_Nm_per_rad=q.cush_stiffness,
        cush_damping_Nms_per_rad=q.cush_damping,
        series_stiffness_at_hub_Nm_per_rad=k_eq,
        series_damping_at_hub_Nms_per_rad=c_eq,
        natural_frequency_rad_s=omega_slow,
        natural_frequency_Hz=omega_slow / (2.0 * math.pi),
        damping_ratio=damping_ratio(c_eq, k_eq, j_eq),
        sprocket_inertia_kg_m2=q.sprocket_inertia,
        sprocket_frequency_rad_s=omega_fast,
        sprocket_frequency_Hz=omega_fast / (2.0 * math.pi),
        sprocket_damping_ratio=damping_ratio(c_chain + q.cush_damping, k_chain + q.cush_stiffness, q.sprocket_inertia),
        substeps=cush_substeps(omega_fast, tick_s),
    )


def _step_limit(omega_rad_s: float, zeta: float, vehicle_inertia_kg_m2: float, q: Drive) -> tuple[float, str]:
    """The explicit loop's largest stable step, s, and the mode that sets
    it: 'chain' or 'vehicle on cush drive', the smaller of their limits."""
    chain_limit, hub_limit = _step_limits_s(omega_rad_s, zeta, vehicle_inertia_kg_m2, q)
    if hub_limit is not None and hub_limit < chain_limit:
        return hub_limit, "vehicle on cush drive"
    return chain_limit, "chain"
