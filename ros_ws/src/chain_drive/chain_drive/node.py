"""``chain_drive_node``: the chain drive in a ROS 2 graph.

The node converts messages to numbers and back, owns the timer, the
parameters, QoS and diagnostics, and leaves every equation to
chain_model_py.  See ``chain_drive_node --help`` for topics and parameters.
"""

from __future__ import annotations

from . import quiet_start  # noqa: F401  first: a signal during the imports below ends the program quietly

# isort: split
import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from builtin_interfaces.msg import Time
from chain_model_py.coupled import LASH_STATES, CoupledDrive, CoupledState
from chain_model_py.messages import brief
from chain_model_py.model import ChainResult
from chain_model_py.paramfile import read_parameter_file
from chain_model_py.simulator import ChainState
from chain_model_py.specs import PARAMETER_SPECS
from chain_model_py.sprockets import SET_KEYS, resolved_values
from chain_model_py.steps import LATE_STEP_PERIODS, SimulationTime, Step
from chain_model_py.swingarm import SwingarmLayout, SwingarmPose, swingarm_angle_error, swingarm_pose
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from chain_model_py import ChainModel, ChainParams, ChainSimulator, ParameterError, ParameterFileError

from .cdr import stamp_of, vector_component
from .input_types import InputTypeWatch
from .node_params import ParameterTypeError, TypedNode, plain_list
from .ros_params import (
    ALL_SPECS,
    DEFAULTS,
    NODE_NAME,
    RCLPY_PARAMETERS,
    NodeConfig,
    default_params_file,
    descriptor,
    to_ros_value,
)
from .runtime import StartupError, params_files, run_node, shutting_down, user_args
from .timing import CLOCK_QOS, LockstepGate, StampedInput, awaited_qos, lockstep_qos, set_stamp, stamp_ns

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR, DiagnosticStatus.STALE)
RCLError = _rclpy.RCLError
MAX_INPUT_SAMPLES_PER_TICK = 10
"""History depth of the engine inputs, and so the most samples of one input
a tick takes: a deeper history would only hold older samples of a
sample-and-hold input and let a flood cost more per tick."""
MAX_JOINT_STATE_BYTES = 16 * 1024
"""Largest engine/joint_state, hub/joint_state or swingarm/joint_state message decoded, bytes
(some 300 joints with 20-character names); a larger one is rejected from its
size alone, so that a tick's decoding stays under a millisecond at any input
rate."""


class HeldSignal:
    """The latest accepted sample of an input, when it arrived (node clock,
    ns) and the header stamp it carried (0 for an unstamped one)."""

    __slots__ = ("header_ns", "received", "stamp_ns", "value")

    def __init__(self) -> None:
        self.value = 0.0
        self.stamp_ns = 0
        self.header_ns = 0
        self.received = False

    def hold(self, value: float, stamp_ns: int, header_ns: int = 0) -> None:
        self.value = value
        self.stamp_ns = stamp_ns
        self.header_ns = header_ns
        self.received = True


def _changes(parameters: Sequence[Parameter]) -> dict[str, Any]:
    """A parameter change as values by name, the node's own parameters only
    (rclpy's, such as use_sim_time, are rclpy's business)."""
    return {p.name: plain_list(p.value) for p in parameters if p.name in ALL_SPECS}


def _with_depth(qos: QoSProfile | int, depth: int) -> QoSProfile:
    """The data QoS with a history of ``depth`` samples."""
    if isinstance(qos, int):
        return QoSProfile(depth=depth)
    return QoSProfile(history=qos.history, depth=depth, reliability=qos.reliability, durability=qos.durability)


def _stamp(now_ns: int) -> Time:
    t = Time()
    set_stamp(t, now_ns)
    return t


class PolledInput:
    """An input topic whose samples the tick takes itself (see
    ChainDriveNode.subscriptions), with its counts for diagnostics."""

    __slots__ = ("handler", "msg_type", "raw", "received", "subscription", "take", "topic")

    def __init__(self, topic: str, subscription: Subscription, handler: Callable[[Any, int], None]) -> None:
        self.topic = topic
        self.subscription = subscription
        self.take = subscription.handle.take_message
        self.msg_type = subscription.msg_type
        self.raw = subscription.raw
        self.handler = handler
        self.received = 0


def _never_called(_msg: Any) -> None:
    """The callback of a polled subscription, which no executor serves."""


class ChainDriveNode(TypedNode):
    """Engine speed and torque in; wheel torque, speed, tensions, losses and
    diagnostics out, stepped on a timer of the node's clock.  In coupled
    mode (drive.mode, fixed at start-up) engine and hub speed in, the
    chain's torque on each side out.  With swingarm.enabled (switchable at
    runtime) the swingarm angle in as well, and the chain's force on the
    rear axle, the centre distance and the clearance out."""

    _sim: ChainSimulator
    """The kinematic mode's stepper (that mode only)."""
    _drive: CoupledDrive
    """The coupled mode's (that mode only)."""
    _pose: SwingarmPose | None
    """The geometry at the current swingarm angle; None while swingarm.enabled is false."""

    def __init__(self, params_files: Sequence[str] = (), **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._params_files = tuple(params_files)
        values, model, config = self._declare_parameters()
        self._values = values
        self._config = config
        self._model = model
        # drive.mode is read-only: the mode, its topics and its stepper stay
        # what they are at start-up.
        self._coupled = model.params.drive.mode == "coupled"
        if self._coupled:
            self._drive = CoupledDrive(model)
        else:
            self._sim = ChainSimulator(model)
        self._step = self._step_coupled if self._coupled else self._step_kinematic
        self._pending: tuple[dict[str, Any], NodeConfig, ChainModel, SwingarmPose | None] | None = None
        self._unlogged_changes: set[str] = set()

        self._speed = HeldSignal()
        self._torque = HeldSignal()
        self._hub = HeldSignal()
        self._swingarm_angle = HeldSignal()
        self._swingarm_source = ""
        """The input that gave the held swingarm angle."""
        self._pose = None
        self._layout: SwingarmLayout | None = None
        self._swingarm_inputs: tuple[PolledInput, ...] = ()
        self._swingarm_outputs: tuple[Publisher, ...] = ()
        self._rejected: dict[str, int] = {}
        self._rejected_since_report = 0
        self._last_rejection = ""
        self._next_warning_s = 0.0
        self._ticks = 0
        self._lockstep = config.lockstep
        self._kept = SimulationTime(config.max_step, self._late_limit_s(config))
        """The simulation's time: the stamp of every output."""
        self._stale_partner_ticks = 0
        """Ticks that waited a whole period for a partner's answer and stepped on its older one."""
        self._due = False
        """A tick waits for the partners' answers (coupled mode, own clock)."""
        self._answered_ns = 0
        self._answer_torque = 0.0
        """The last wheel/wrench: its stamp and torque, to answer a repeated tick."""
        self._state: ChainState | None = None
        self._coupled_state: CoupledState | None = None
        self._over_rated_s = 0.0
        self._over_rated_peak_N = 0.0
        """The highest tight-span tension over the rated load since the last report (0: none)."""
        self._time: Clock = self.get_clock()
        self._report_start_s = time.monotonic()
        self._received_at_report: dict[str, int] = {}

        qos: QoSProfile | int = qos_profile_sensor_data if config.qos_profile == "sensor_data" else config.qos_depth
        self._input_depth = min(
            qos_profile_sensor_data.depth if config.qos_profile == "sensor_data" else config.qos_depth,
            MAX_INPUT_SAMPLES_PER_TICK,
        )
        self._qos = qos
        # In lockstep the partners' stamped speeds are awaited: served as they
        # come, so that their arrival can start the tick.
        self._engine_stamped = StampedInput("engine/twist or engine/joint_state")
        self._hub_stamped = StampedInput("hub/twist or hub/joint_state")
        self._awaits = self._lockstep and self._coupled
        self._make_inputs(_with_depth(qos, self._input_depth))
        self._make_outputs(lockstep_qos(config.qos_depth) if self._lockstep else qos)
        self._apply_swingarm(self._swingarm_pose_for(model.params))
        self.add_pre_set_parameters_callback(self._on_pre_set)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._on_post_set)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self._gate: LockstepGate | None = None
        self._clock_subscription: tuple[Subscription, ...] = ()
        if self._lockstep:
            awaited = (self._engine_stamped, self._hub_stamped) if self._coupled else ()
            # The chain steps its first tick on the partners' initial states, as
            # the one-process loop does; they publish those without waiting.
            self._gate = LockstepGate(self._kept, awaited, self._lockstep_tick, self._resend, await_first=True)
            clock = self.create_subscription(ClockMsg, "/clock", self._on_clock, CLOCK_QOS, raw=True)
            self._clock_subscription = (clock,)
            if not self.get_parameter("use_sim_time").value:
                self.get_logger().warning("lockstep without use_sim_time: the node's own clock stays wall time")
            self._timer = None
        else:
            self._timer = self.create_timer(1.0 / config.rate_hz, self._tick)
        self._input_types = InputTypeWatch(
            self,
            lambda: (*(s.subscription for s in (*self._inputs, *self._served_inputs)), *self._clock_subscription),
        )
        # Diagnostics keep their 1 Hz on the steady clock even when sim time stands still.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_timer = self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self._active_timer = self.create_timer(0.1, self._refresh, clock=steady)
        p = model.params
        self.get_logger().info(
            f"{p.driving_teeth}/{p.driven_teeth} sprockets ({self._set_label(p)}), {config.rate_hz:g} Hz, "
            f"qos {config.qos_profile}"
            + (", lockstep" if self._lockstep else "")
            + (", coupled drive" if self._coupled else "")
            + (", swingarm" if self._pose is not None else "")
        )

    def _declare_parameters(self) -> tuple[dict[str, Any], ChainModel, NodeConfig]:
        """Declare every parameter with its descriptor and default, resolve
        the start-up values (resolved_values' rule) and show the teeth a set
        resolved to.  Raises StartupError naming where a bad value came from."""
        overridden = set(self.startup_overrides())
        self.warn_unknown_overrides({*ALL_SPECS, *RCLPY_PARAMETERS})
        for name, spec in ALL_SPECS.items():
            try:
                self.declare_typed(name, to_ros_value(spec, DEFAULTS[name]), descriptor(spec), spec.kind)
            except ParameterTypeError as exc:
                raise StartupError(f"{self._origin(name)}: {exc}") from None
            except (InvalidParameterTypeException, InvalidParameterValueException, ParameterException) as exc:
                raise StartupError(f"{self._origin(name)}: parameter '{name}': {exc}") from None
        declared = {name: plain_list(self.get_parameter(name).value) for name in ALL_SPECS}
        try:
            values = resolved_values(DEFAULTS, {k: declared[k] for k in overridden if k in ALL_SPECS})
            params, config = self._validate(values)
            model = ChainModel(params)
        except ParameterError as exc:
            raise StartupError(f"{self._origin(exc.key)}: {exc.key}: {exc.message}") from None
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        resolved = [Parameter(k, value=values[k]) for k in ("sprocket_set", *SET_KEYS) if values[k] != declared[k]]
        if resolved:
            self.set_parameters(resolved)
        return values, model, config

    def _origin(self, key: str) -> str:
        """Where the start-up value of ``key`` came from: the last parameter
        file that sets it for this node (rcl lets files win over -p), the
        command line, or the built-in defaults."""
        for path in reversed(self._params_files):
            try:
                if key in read_parameter_file(path, self.get_name(), self.get_namespace()):
                    return path
            except ParameterFileError:
                continue
        return "command line" if key in self.startup_overrides() else "the built-in defaults"

    # -- inputs --------------------------------------------------------------

    @property
    def subscriptions(self) -> Iterator[Subscription]:
        """The subscriptions executors serve: all but the engine, hub and
        swingarm inputs, which the tick takes itself (:meth:`_take_inputs`;
        the swingarm's come and go with swingarm.enabled).  A sample-and-hold
        input needs only its newest samples, so under any input rate DDS
        drops the excess in its keep-last history at no cost to the node,
        and no flood can queue callbacks ahead of the timer."""
        polled = self._polled
        return (s for s in super().subscriptions if s not in polled)

    _polled: frozenset[Subscription] = frozenset()

    def _make_inputs(self, qos: QoSProfile | int) -> None:
        def polled(
            msg_type: type, topic: str, handler: Callable[[Any, int], None], depth: QoSProfile | int, raw: bool = False
        ) -> PolledInput:
            subscription = self.create_subscription(msg_type, topic, _never_called, depth, raw=raw)
            return PolledInput(topic, subscription, handler)

        # A JointState can be of any size: taken raw, it costs only its copy
        # until its size is checked (_joint_index), and DDS holds only the
        # newest one, so that a flood of huge ones holds a single message in
        # memory.
        def served(
            msg_type: type, topic: str, handler: Callable[[Any, int], None], depth: QoSProfile | int, raw: bool = False
        ) -> PolledInput:
            """A partner's stamped answer (coupled mode): taken as it comes,
            then a tick waiting for it may go."""

            def on_message(msg: Any) -> None:
                source.received += 1
                if self._gate is not None:
                    handler(msg, self._kept.time_ns)
                    self._gate.poke()
                else:
                    handler(msg, self._time.now().nanoseconds)
                    if self._due and self._partners_answered():
                        self._run_tick()

            source = PolledInput(topic, self.create_subscription(msg_type, topic, on_message, depth, raw=raw), handler)
            return source

        self._polled_input = polled
        newest = _with_depth(qos, 1)
        speed = polled(Float64, "engine/speed", lambda m, t: self._on_speed("engine/speed", m.data, t), qos)
        twist = (TwistStamped, "engine/twist", self._on_engine_twist_bytes, qos)
        self._served_inputs: tuple[PolledInput, ...] = ()
        if self._coupled:
            # The engine model gives the speed only: the chain gives it its torque back.
            # The partners' stamped answers: their arrival lets a tick that waits
            # for them go.  A partner's next tick can be queued behind the one a
            # lockstep tick reads.
            # A JointState may be huge: few held.  In lockstep transient local, so
            # that a partner's first answers reach a subscription matched late.
            joints = awaited_qos(3) if self._awaits else newest
            answers = awaited_qos(self._input_depth) if self._awaits else qos
            stamped = (
                (TwistStamped, "engine/twist", self._on_engine_twist_bytes, answers),
                (JointState, "engine/joint_state", self._on_engine_velocity_bytes, joints),
                (TwistStamped, "hub/twist", self._on_hub_twist_bytes, answers),
                (JointState, "hub/joint_state", self._on_hub_velocity_bytes, joints),
            )
            self._served_inputs = tuple(served(*s, raw=True) for s in stamped)
            # Only stamped speeds can say which tick they answer: none else in lockstep.
            self._mode_inputs: tuple[PolledInput, ...] = (
                ()
                if self._awaits
                else (
                    speed,
                    polled(Float64, "hub/speed", lambda m, t: self._on_hub_speed("hub/speed", m.data, t), qos),
                )
            )
        else:
            self._mode_inputs = (
                speed,
                polled(Float64, "engine/torque", lambda m, t: self._on_torque("engine/torque", m.data, t), qos),
                polled(*twist, raw=True),
                polled(WrenchStamped, "engine/wrench", self._on_wrench_bytes, qos, raw=True),
                polled(JointState, "engine/joint_state", self._on_joint_state_bytes, newest, raw=True),
            )
        self._inputs: tuple[PolledInput, ...] = self._mode_inputs
        self._polled = frozenset(i.subscription for i in self._inputs)

    def _take_inputs(self, now_ns: int) -> None:
        """Take what arrived since the last tick, at most the QoS depth per
        topic, and check and count every sample."""
        depth = self._input_depth
        for source in self._inputs:
            for _ in range(depth):
                taken = source.take(source.msg_type, source.raw)
                if taken is None:
                    break
                source.received += 1
                source.handler(taken[0], now_ns)

    def _stamped_vector(
        self, topic: str, data: bytes, msg_type: type, vector: int, stamped: StampedInput | None = None
    ) -> tuple[int, float] | None:
        """(stamp ns, component ``axis`` of vector ``vector``) of a raw
        TwistStamped or WrenchStamped (chain_drive.cdr), or None with the
        message rejected (and, awaited, its tick answered with no value)."""
        if len(data) > MAX_JOINT_STATE_BYTES:
            self._reject(topic, f"message of {len(data)} bytes is over the limit of {MAX_JOINT_STATE_BYTES}")
            self._answered_without_value(data, msg_type, stamped)
            return None
        try:
            return stamp_of(data, msg_type), vector_component(data, msg_type, vector, self._config.axis)
        except RuntimeError as exc:  # rclpy's RMWError: bytes that are not the type
            self._reject(topic, f"undecodable message: {brief(str(exc))}")
            self._answered_without_value(data, msg_type, stamped)
            return None

    def _answered_without_value(self, data: bytes, msg_type: type, stamped: StampedInput | None) -> None:
        """A partner's rejected answer still answers its tick, if its stamp
        can be read: the tick then steps on the value held before."""
        if stamped is None or not self._awaits:
            return
        with contextlib.suppress(RuntimeError):  # not even a stamp: nothing answers
            stamped.offer(stamp_of(data, msg_type), None)

    def _on_engine_twist_bytes(self, data: bytes, now_ns: int) -> None:
        found = self._stamped_vector("engine/twist", data, TwistStamped, 1, self._engine_stamped)
        if found is not None:
            self._on_speed("engine/twist", found[1], now_ns, found[0])

    def _on_hub_twist_bytes(self, data: bytes, now_ns: int) -> None:
        found = self._stamped_vector("hub/twist", data, TwistStamped, 1, self._hub_stamped)
        if found is not None:
            self._on_hub_speed("hub/twist", found[1], now_ns, found[0])

    def _on_wrench_bytes(self, data: bytes, now_ns: int) -> None:
        found = self._stamped_vector("engine/wrench", data, WrenchStamped, 1)
        if found is not None:
            self._on_torque("engine/wrench", found[1], now_ns)

    def _accept(
        self,
        topic: str,
        value: float,
        now_ns: int,
        signal: HeldSignal,
        check: Callable[[float], str | None],
        header_ns: int = 0,
        stamped: StampedInput | None = None,
    ) -> None:
        error = check(value)
        if error is not None:
            self._reject(topic, error)
        if stamped is not None and self._awaits and header_ns:
            # Awaited: a rejected sample still answers for its tick, holding the value before.
            stamped.offer(header_ns, None if error is not None else value)
        elif error is None:
            signal.hold(value, now_ns, header_ns)

    def _on_speed(self, topic: str, value: float, now_ns: int, header_ns: int = 0) -> None:
        self._accept(topic, value, now_ns, self._speed, self._model.speed_error, header_ns, self._engine_stamped)

    def _on_torque(self, topic: str, value: float, now_ns: int) -> None:
        self._accept(topic, value, now_ns, self._torque, self._model.torque_error)

    def _on_hub_speed(self, topic: str, value: float, now_ns: int, header_ns: int = 0) -> None:
        self._accept(topic, value, now_ns, self._hub, self._model.speed_error, header_ns, self._hub_stamped)

    def _on_swingarm_angle(self, topic: str, value: float, now_ns: int) -> None:
        """An angle is checked against the layout (finite, within +/- pi/2,
        sprockets apart) in a microsecond; the geometry follows once per tick
        (_update_pose)."""
        layout = self._layout
        if layout is None:  # swingarm.enabled went false with the sample in flight
            return
        error = swingarm_angle_error(layout, value)
        if error is not None:
            self._reject(topic, error)
            return
        self._swingarm_angle.hold(value, now_ns)
        self._swingarm_source = topic

    def _on_swingarm_joint_bytes(self, data: bytes, now_ns: int) -> None:
        topic = "swingarm/joint_state"
        found = self._joint_index(topic, data, self._config.swingarm_joint)
        if found is None:
            return
        msg, i = found
        if i < len(msg.position):
            self._on_swingarm_angle(topic, msg.position[i], now_ns)
        else:
            self._reject(topic, "message has no position for the joint")

    def _joint_index(self, topic: str, data: bytes, name: str) -> tuple[JointState, int] | None:
        """The JointState in ``data`` and the index of joint ``name`` (the
        first joint if empty), or None with the message rejected."""
        if len(data) > MAX_JOINT_STATE_BYTES:
            self._reject(topic, f"message of {len(data)} bytes is over the limit of {MAX_JOINT_STATE_BYTES}")
            return None
        try:
            msg = deserialize_message(data, JointState)
        except RuntimeError as exc:  # rclpy's RMWError: bytes that are not a JointState
            self._reject(topic, f"undecodable message: {brief(str(exc))}")
            return None
        if not name:
            return msg, 0
        if name not in msg.name:
            self._reject(topic, f"no joint {brief(name)} in the message")
            return None
        return msg, list(msg.name).index(name)

    def _on_velocity_bytes(
        self,
        topic: str,
        data: bytes,
        name: str,
        on_speed: Callable[[str, float, int, int], None],
        stamped: StampedInput,
        now_ns: int,
    ) -> None:
        """A JointState of which only the joint's velocity is an input (coupled mode)."""
        found = self._joint_index(topic, data, name)
        if found is None:
            self._answered_without_value(data, JointState, stamped)
            return
        msg, i = found
        header_ns = stamp_ns(msg.header.stamp)
        if i < len(msg.velocity):
            on_speed(topic, msg.velocity[i], now_ns, header_ns)
        else:
            self._reject(topic, "message has no velocity for the joint")
            if self._awaits and header_ns:
                stamped.offer(header_ns, None)

    def _on_engine_velocity_bytes(self, data: bytes, now_ns: int) -> None:
        self._on_velocity_bytes(
            "engine/joint_state", data, self._config.engine_joint, self._on_speed, self._engine_stamped, now_ns
        )

    def _on_hub_velocity_bytes(self, data: bytes, now_ns: int) -> None:
        self._on_velocity_bytes(
            "hub/joint_state", data, self._config.hub_joint, self._on_hub_speed, self._hub_stamped, now_ns
        )

    def _on_joint_state_bytes(self, data: bytes, now_ns: int) -> None:
        topic = "engine/joint_state"
        found = self._joint_index(topic, data, self._config.engine_joint)
        if found is None:
            return
        msg, i = found
        if i < len(msg.velocity):
            self._on_speed(topic, msg.velocity[i], now_ns)
        if i < len(msg.effort):
            self._on_torque(topic, msg.effort[i], now_ns)
        if i >= len(msg.velocity) and i >= len(msg.effort):
            self._reject(topic, "message has neither velocity nor effort for the joint")

    def _reject(self, topic: str, reason: str) -> None:
        self._rejected[topic] = self._rejected.get(topic, 0) + 1
        self._rejected_since_report += 1
        self._last_rejection = f"{topic}: {reason}"
        now = time.monotonic()
        # rclpy's own throttle inspects the caller on every call (~0.2 ms):
        # too slow for a flood of rejections, so the check comes first.
        if now >= self._next_warning_s:
            self._next_warning_s = now + 1.0
            self.get_logger().warning(f"rejected {self._last_rejection}")

    # -- the step ------------------------------------------------------------

    def _late_limit_s(self, config: NodeConfig) -> float | None:
        """The longest step a late tick integrates on the node's own clock:
        the coupled drive is a dynamic element between two explicit models
        (timing.LATE_STEP_PERIODS); the kinematic mode is static, so it
        integrates any step.  In lockstep the clock sets every step."""
        if self._coupled and not config.lockstep:
            return LATE_STEP_PERIODS / config.rate_hz
        return None

    def _tick(self) -> None:
        """A tick of the timer on the node's clock (not in lockstep).  In
        coupled mode it waits for the partners' answers to the last tick, up
        to the next one: then it steps on what they last sent, and counts it."""
        if self._time.now().nanoseconds == 0:
            # Sim time before the first /clock: there is no time to step in.
            return
        if self._coupled:
            if self._due:
                self._stale_partner_ticks += 1
            elif not self._partners_answered():
                self._due = True
                return
        self._run_tick()

    def _partners_answered(self) -> bool:
        """Whether each speed from a stamped source carries the last tick's
        stamp or a later one (an unstamped source cannot say: never waited for)."""
        last = self._kept.time_ns if self._kept.last_ns is not None else 0
        return all(s.header_ns == 0 or s.header_ns >= last for s in (self._speed, self._hub))

    def _run_tick(self) -> None:
        self._due = False
        now_ns = self._time.now().nanoseconds
        step = self._kept.advance(now_ns)
        try:
            self._take_inputs(now_ns)
            if self._pose is not None:
                self._update_pose()
            self._step(step, now_ns)
        except RuntimeError:  # rclpy's errors from taking or publishing: the steps raise nothing else
            # Shut down by a signal within the tick: taking from a subscription
            # then fails with a bare RuntimeError, publishing with RCLError.
            if not shutting_down(self.context):
                raise

    def _on_clock(self, data: bytes) -> None:
        assert self._gate is not None
        try:
            t_ns = stamp_of(data, ClockMsg)
        except RuntimeError as exc:  # bytes that are not a Clock
            self._reject("/clock", f"undecodable message: {brief(str(exc))}")
            return
        self._gate.on_clock(t_ns)

    def _lockstep_tick(self, t_ns: int, step: Step, previous_ns: int | None) -> None:
        """A lockstep tick at ``t_ns``: the inputs published for it, and in
        coupled mode the partners' speeds stamped at the tick before."""
        try:
            # Every tick, so that a subscriber matched since the last one gets
            # this tick (a conductor starts once its participants are matched).
            self._update_active()
            self._take_inputs(t_ns)
            if self._awaits and previous_ns is not None:
                for signal, stamped in ((self._speed, self._engine_stamped), (self._hub, self._hub_stamped)):
                    value = stamped.value_at(previous_ns)
                    if value is not None:
                        signal.hold(value, t_ns, previous_ns)
            if self._pose is not None:
                self._update_pose()
            self._step(step, t_ns)
            if self._answered_ns != t_ns:
                # Nothing stepped (a held input the limits refuse): the tick is
                # still answered, with the torque held, or the graph would wait.
                self._publish_wrench(_stamp(t_ns), self._answer_torque)
        except RuntimeError:
            if not shutting_down(self.context):
                raise

    def _resend(self) -> None:
        """The conductor repeated a tick this node has stepped: its answer again."""
        try:
            self._publish_wrench(_stamp(self._answered_ns), self._answer_torque)
        except RuntimeError:
            if not shutting_down(self.context):
                raise

    def _step_kinematic(self, step: Step, now_ns: int) -> None:
        # In lockstep an input that has not come yet is 0, as chain-bag replay holds it.
        if not (self._lockstep or (self._speed.received and self._torque.received)):
            return
        torque = self._torque.value
        cfg = self._config
        if cfg.stale_input_action == "fade":
            age = (now_ns - min(self._speed.stamp_ns, self._torque.stamp_ns)) * 1e-9
            if age > cfg.input_timeout:
                torque *= max(0.0, 1.0 - (age - cfg.input_timeout) / cfg.stale_fade_time)
        try:
            state = self._sim.step(step.dt_s, self._speed.value, torque)
        except ValueError as exc:
            # A held input the current limits no longer allow.
            self._reject("held input", str(exc))
            return
        self._state = state
        self._ticks += 1
        stamp = _stamp(self._kept.time_ns)
        self._publish(state, stamp)
        if self._pose is not None:
            self._publish_swingarm(state.result, stamp)
        self._publish_wrench(stamp, state.wheel_torque_Nm)

    def _step_coupled(self, step: Step, now_ns: int) -> None:
        """Both speeds are held when stale: there is no input torque to fade.
        On the own clock a late tick (one that waited for the partners, or
        a stalled host's) is stepped as LATE_STEP_PERIODS periods
        (timing.SimulationTime), which the paced models follow through the
        stamps; integrated on the held speeds, a gap would stretch the chain
        by their last difference times the gap."""
        if not (self._lockstep or (self._speed.received and self._hub.received)):
            return
        try:
            state = self._drive.step(step.dt_s, self._speed.value, self._hub.value)
        except (ValueError, ArithmeticError) as exc:  # the second: the cush drive's root, not expected
            self._reject("held input", str(exc))
            return
        self._coupled_state = state
        self._ticks += 1
        if state.over_rated:
            # Counted on the simulation's time, like the energy: a jump adds nothing.
            self._over_rated_s += step.dt_s
            self._over_rated_peak_N = max(self._over_rated_peak_N, state.result.tight_tension_N)
        stamp = _stamp(self._kept.time_ns)
        self._publish_coupled(state, stamp)
        if self._pose is not None:
            self._publish_swingarm(state.result, stamp)
        self._publish_wrench(stamp, state.hub_torque_Nm)

    def _make_outputs(self, qos: QoSProfile | int) -> None:
        self._out_qos = qos
        pub = self.create_publisher
        self._p_torque = pub(Float64, "wheel/torque", qos)
        self._p_speed = pub(Float64, "wheel/speed", qos)
        self._p_wrench = pub(WrenchStamped, "wheel/wrench", qos)
        self._p_twist = pub(TwistStamped, "wheel/twist", qos)
        if not self._coupled:
            # In coupled mode the wheel's angle is the vehicle model's own state.
            self._p_joint = pub(JointState, "wheel/joint_state", qos)
        self._p_eff = pub(Float64, "chain/efficiency", qos)
        self._p_eff_t = pub(Float64, "chain/tension_efficiency", qos)
        self._p_tight = pub(Float64, "chain/tight_span_tension", qos)
        self._p_slack = pub(Float64, "chain/slack_span_tension", qos)
        self._p_loss = pub(Float64, "chain/loss_power", qos)
        self._p_diag = pub(DiagnosticArray, "/diagnostics", 10)
        self._mode_outputs: tuple[Publisher, ...]
        chain = (self._p_eff, self._p_eff_t, self._p_tight, self._p_slack, self._p_loss)
        wheel = (self._p_torque, self._p_speed, self._p_wrench, self._p_twist)
        if self._coupled:
            self._p_load = pub(Float64, "engine/load_torque", qos)
            self._p_load_wrench = pub(WrenchStamped, "engine/load_wrench", qos)
            self._p_stretch = pub(Float64, "chain/stretch", qos)
            self._p_force = pub(Float64, "chain/force", qos)
            self._mode_outputs = (*wheel, self._p_load, self._p_load_wrench, self._p_stretch, self._p_force, *chain)
        else:
            self._mode_outputs = (*wheel, self._p_joint, *chain)
        self._outputs: tuple[Publisher, ...] = self._mode_outputs
        self._always = frozenset((self._p_wrench, self._p_load_wrench) if self._coupled else (self._p_wrench,))
        self._active: frozenset[Any] = frozenset()
        # Messages are filled in place each tick; publish() serialises at once.
        self._m = Float64()
        self._make_stamped(self._config)

    def _make_stamped(self, config: NodeConfig) -> None:
        """Fresh stamped messages for the configured frame, joint and axis:
        a reused message would keep the last value on an axis left behind."""
        self._m_axle_wrench = WrenchStamped()
        self._m_axle_wrench.header.frame_id = config.swingarm_frame_id
        self._m_wrench = WrenchStamped()
        self._m_wrench.header.frame_id = config.wheel_frame_id
        self._m_twist = TwistStamped()
        self._m_twist.header.frame_id = config.wheel_frame_id
        if self._coupled:
            self._m_load_wrench = WrenchStamped()
            self._m_load_wrench.header.frame_id = config.engine_frame_id
        else:
            self._m_joint = JointState(name=[config.wheel_joint])

    def _refresh(self) -> None:
        """At 10 Hz: note which outputs have subscribers (a write to a topic
        nobody reads costs as much as the step itself; a new subscriber is
        served within a tenth of a second), and log the parameter changes
        accepted since the last call in one line: ``ros2 param load`` sets a
        file's parameters one by one."""
        try:
            self._update_active()
        except RuntimeError:  # as in _tick: a signal shut the context down meanwhile
            if not shutting_down(self.context):
                raise
            return
        if self._unlogged_changes:
            names = sorted(self._unlogged_changes)
            self._unlogged_changes.clear()
            shown = ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")
            p = self._model.params
            self.get_logger().info(
                f"parameters changed: {shown}; now {p.driving_teeth}/{p.driven_teeth} sprockets ({self._set_label(p)})"
            )

    def _publish(self, state: ChainState, stamp: Time) -> None:
        active = self._active
        if not active:
            return
        self._publish_floats(
            active, ((self._p_torque, state.wheel_torque_Nm), (self._p_speed, state.wheel_speed_rad_s)), state.result
        )
        self._publish_twist(active, stamp, state.wheel_speed_rad_s)
        if self._p_joint in active:
            j = self._m_joint
            j.header.stamp = stamp
            j.position = [state.driven_angle_rad]
            j.velocity = [state.wheel_speed_rad_s]
            j.effort = [state.wheel_torque_Nm]
            self._p_joint.publish(j)

    def _publish_floats(self, active: frozenset[Any], own: tuple[tuple[Any, float], ...], r: ChainResult) -> None:
        """The mode's own Float64 outputs and the chain/* ones, to the topics
        with subscribers; the one message is filled in place."""
        m = self._m
        for publisher, value in (
            *own,
            (self._p_eff, r.efficiency),
            (self._p_eff_t, r.tension_efficiency),
            (self._p_tight, r.tight_tension_N),
            (self._p_slack, r.slack_tension_N),
            (self._p_loss, r.loss_power_W),
        ):
            if publisher in active:
                m.data = value
                publisher.publish(m)

    def _publish_twist(self, active: frozenset[Any], stamp: Time, speed: float) -> None:
        if self._p_twist in active:
            t = self._m_twist
            t.header.stamp = stamp
            setattr(t.twist.angular, self._config.axis, speed)
            self._p_twist.publish(t)

    def _publish_wrench(self, stamp: Time, torque: float) -> None:
        """wheel/wrench, the tick's last message: a lockstep conductor awaits it."""
        self._answer_torque = torque
        self._answered_ns = stamp_ns(stamp)
        if self._p_wrench in self._active:
            w = self._m_wrench
            w.header.stamp = stamp
            setattr(w.wrench.torque, self._config.axis, torque)
            self._p_wrench.publish(w)

    def _publish_coupled(self, state: CoupledState, stamp: Time) -> None:
        active = self._active
        if not active:
            return
        hub_speed = self._hub.value
        own = (
            (self._p_load, state.load_torque_Nm),
            (self._p_torque, state.hub_torque_Nm),
            (self._p_speed, hub_speed),
            (self._p_stretch, state.stretch_m),
            (self._p_force, state.chain_force_N),
        )
        self._publish_floats(active, own, state.result)
        self._publish_twist(active, stamp, hub_speed)
        if self._p_load_wrench in active:
            w = self._m_load_wrench
            w.header.stamp = stamp
            setattr(w.wrench.torque, self._config.axis, state.load_torque_Nm)
            self._p_load_wrench.publish(w)

    # -- the swingarm ----------------------------------------------------------

    def _swingarm_pose_for(self, params: ChainParams) -> SwingarmPose | None:
        """The geometry for ``params`` at the current angle: the held input's
        while swingarm.enabled stays true, else swingarm.angle; None when
        disabled.  Raises ValueError when the sprockets would overlap there."""
        if not params.swingarm.enabled:
            return None
        held = self._swingarm_angle
        angle = held.value if held.received and self._pose is not None else params.swingarm.angle
        return swingarm_pose(params.swingarm_layout(), angle)

    def _update_active(self) -> None:
        """The outputs to publish: those with subscribers, and in lockstep
        the partners' (the answer a conductor awaits, wheel/wrench, and
        engine/load_wrench), whose first ticks must reach a subscription
        matched late (transient local)."""
        active = frozenset(p for p in self._outputs if p.get_subscription_count() > 0)
        self._active = active | self._always if self._lockstep else active

    def _apply_swingarm(self, pose: SwingarmPose | None) -> None:
        """Switch the swingarm's topics on or off with swingarm.enabled, and
        take the new geometry (and in coupled mode its lash)."""
        if pose is not None and not self._swingarm_inputs:
            qos = self._qos
            polled = self._polled_input
            self._swingarm_inputs = (
                polled(
                    Float64,
                    "swingarm/angle",
                    lambda m, t: self._on_swingarm_angle("swingarm/angle", m.data, t),
                    _with_depth(qos, self._input_depth),
                ),
                polled(
                    JointState, "swingarm/joint_state", self._on_swingarm_joint_bytes, _with_depth(qos, 1), raw=True
                ),
            )
            pub, out = self.create_publisher, self._out_qos
            self._p_axle_wrench = pub(WrenchStamped, "chain/axle_wrench", out)
            self._p_center = pub(Float64, "chain/center_distance", out)
            self._p_clearance = pub(Float64, "chain/clearance", out)
            self._swingarm_outputs = (self._p_axle_wrench, self._p_center, self._p_clearance)
        elif pose is None and self._swingarm_inputs:
            for source in self._swingarm_inputs:
                self._received_at_report.pop(source.topic, None)
                self.destroy_subscription(source.subscription)
            for publisher in self._swingarm_outputs:
                self.destroy_publisher(publisher)
            self._active = self._active - frozenset(self._swingarm_outputs)
            self._swingarm_inputs, self._swingarm_outputs = (), ()
            self._swingarm_angle = HeldSignal()
            self._swingarm_source = ""
        self._inputs = (*self._mode_inputs, *self._swingarm_inputs)
        self._polled = frozenset(i.subscription for i in self._inputs)
        self._outputs = (*self._mode_outputs, *self._swingarm_outputs)
        self._active &= frozenset(self._outputs)
        self._layout = None if pose is None else self._model.params.swingarm_layout()
        self._set_pose(pose)

    def _set_pose(self, pose: SwingarmPose | None) -> None:
        self._pose = pose
        if self._coupled:
            # The lash follows the geometry: the chain's extra length at this angle.
            self._drive.set_lash(None if pose is None else max(pose.extra_length_m, 0.0))

    def _update_pose(self) -> None:
        """The geometry anew when the held angle moved: once per tick at most
        (swingarm_pose, about 50 us); the loads are taken per tick from its
        span directions (SwingarmPose.loads, under a microsecond)."""
        pose, held = self._pose, self._swingarm_angle
        if pose is None or not held.received or held.value == pose.swingarm_angle_rad or self._layout is None:
            return
        try:
            self._set_pose(swingarm_pose(self._layout, held.value))
        except ValueError as exc:  # checked when it arrived, so not expected
            self._reject("held input", str(exc))
            held.value = pose.swingarm_angle_rad

    def _publish_swingarm(self, r: ChainResult, stamp: Time) -> None:
        """chain/axle_wrench: the span forces' resultant on the rear axle
        (force.x, force.z) and their moment about the pivot on their own
        lines (torque.y), which is where the frame's origin is, so that the
        wrench is the chain's pull on swingarm and wheel together (the
        chain's part of anti-squat); chain/center_distance, chain/clearance."""
        active, pose = self._active, self._pose
        if not active or pose is None:
            return
        if self._p_axle_wrench in active:
            fx, fz, moment, _ = pose.loads(*_span_tensions(r))
            w = self._m_axle_wrench
            w.header.stamp = stamp
            w.wrench.force.x = fx
            w.wrench.force.z = fz
            w.wrench.torque.y = moment
            self._p_axle_wrench.publish(w)
        m = self._m
        for publisher, value in ((self._p_center, pose.center_distance_m), (self._p_clearance, pose.clearance_m)):
            if publisher in active:
                m.data = value
                publisher.publish(m)

    # -- parameters ------------------------------------------------------------

    def _validate(self, values: dict[str, Any]) -> tuple[ChainParams, NodeConfig]:
        core = {name: values[name] for name in PARAMETER_SPECS}
        params = ChainParams.from_values(core, source="parameters", base_dir=_share_params_dir())
        return params, NodeConfig.from_values(values)

    def _on_pre_set(self, parameters: list[Parameter]) -> list[Parameter]:
        """Add the sprocket parameters a change implies (resolved_values'
        rule), so that rclpy stores what the model will run.  Any value a
        client can send passes through untouched when it cannot be resolved:
        rclpy's type check or _on_set then rejects it with the reason."""
        try:
            resolved = resolved_values(self._values, _changes(parameters))
        except (ParameterError, TypeError, ValueError):
            return parameters
        named = {p.name for p in parameters}
        implied = [
            Parameter(k, value=resolved[k])
            for k in ("sprocket_set", *SET_KEYS)
            if k not in named and resolved[k] != self._values[k]
        ]
        return [*parameters, *implied]

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate the change as a whole; build the new model now, so that
        applying it between ticks cannot fail."""
        self._pending = None
        for p in parameters:
            if p.name not in ALL_SPECS and p.name not in RCLPY_PARAMETERS:
                return SetParametersResult(successful=False, reason=f"{brief(p.name)}: not a parameter of {NODE_NAME}")
        try:
            values = resolved_values(self._values, _changes(parameters))
            params, config = self._validate(values)
            model = ChainModel(params)
        except (ParameterError, TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        try:
            pose = self._swingarm_pose_for(params)
        except ValueError as exc:  # the held angle's: swingarm.angle was checked with the parameters
            return SetParametersResult(successful=False, reason=f"swingarm: at the current swingarm angle: {exc}")
        self._pending = (values, config, model, pose)
        return SetParametersResult(successful=True)

    def _on_post_set(self, parameters: list[Parameter]) -> None:
        if any(p.name == "use_sim_time" for p in parameters) and self._timer is not None:
            self._restart_timer()
        if self._pending is None:
            return
        values, config, model, pose = self._pending
        self._pending = None
        self._unlogged_changes.update(k for k, v in values.items() if v != self._values[k])
        self._values = values
        self._config = config
        self._kept.configure(config.max_step, self._late_limit_s(config))
        self._make_stamped(config)
        self._model = model
        if self._coupled:
            self._drive.set_model(model)
        else:
            self._sim.set_model(model)
        self._apply_swingarm(pose)

    def _restart_timer(self) -> None:
        """A new tick timer for the clock's new time source.  A timer made
        before a runtime switch to sim time did not tick at all for 15 s in
        2 of 5 runs on a loaded host (the events executor's timer thread
        keeps the old schedule); one made now starts as one made at
        start-up with use_sim_time, which ticks.
        The switch is not a jump of the simulated time: nothing is stepped
        across it, and it is not counted as one."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._kept.restart()
        self._timer = self.create_timer(1.0 / self._config.rate_hz, self._tick)

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """~/reset: the drive back to rest, the chain whole (a broken chain
        is repaired), energy totals zero; the parameters stay."""
        if self._coupled:
            self._drive.reset()
            self._coupled_state = None
        else:
            self._sim.reset()
            self._state = None
        self._over_rated_s = 0.0
        self._over_rated_peak_N = 0.0
        response.success = True
        response.message = "chain drive reset: at rest, the chain whole, energy totals zero"
        self.get_logger().info(response.message)
        return response

    @staticmethod
    def _set_label(p: ChainParams) -> str:
        return f"set {p.sprocket_set}" if p.sprocket_set else "custom"

    # -- diagnostics -------------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        now_ns = self._time.now().nanoseconds
        try:
            self._input_types.check()
            status = self.diagnostic_status(now_ns)
            arr = DiagnosticArray()
            arr.header.stamp = _stamp(now_ns)
            arr.status = [status]
            self._p_diag.publish(arr)
        except RCLError:
            if not shutting_down(self.context):
                raise
        self._rejected_since_report = 0
        self._over_rated_peak_N = 0.0
        self._kept.jumps_since_report.clear()
        self._report_start_s = time.monotonic()
        for source in (*self._inputs, *self._served_inputs):
            self._received_at_report[source.topic] = source.received

    def _input_rates(self) -> list[tuple[str, str]]:
        """Samples taken per second on each input since the last report."""
        period = max(time.monotonic() - self._report_start_s, 1e-3)
        return [
            (f"input_rate_hz {s.topic}", f"{(s.received - self._received_at_report.get(s.topic, 0)) / period:.1f}")
            for s in (*self._inputs, *self._served_inputs)
        ]

    def diagnostic_status(self, now_ns: int) -> DiagnosticStatus:
        p = self._model.params
        cfg = self._config
        hardware = p.sprocket_set or f"custom {p.driving_teeth}/{p.driven_teeth}"
        kv: list[tuple[str, str]] = [
            ("sprocket_set", p.sprocket_set),
            ("driving_teeth", str(p.driving_teeth)),
            ("driven_teeth", str(p.driven_teeth)),
            ("ticks", str(self._ticks)),
            *self._input_rates(),
            ("rejected_total", str(sum(self._rejected.values()))),
            *((f"rejected {topic}", str(n)) for topic, n in sorted(self._rejected.items())),
            ("last_rejection", self._last_rejection),
            *self._kept.diagnostic_values(now_ns),
            *self._input_types.diagnostic_values(),
            ("lockstep", str(self._lockstep).lower()),
            ("stale_input_action", cfg.stale_input_action),
        ]
        gate = self._gate
        lockstep_waits = gate.waiting_for if gate is not None else []
        if gate is not None:
            kv += [
                ("lockstep_waiting_for", ", ".join(lockstep_waits)),
                ("lockstep_resends", str(gate.resends)),
                ("lockstep_skipped_ticks", str(gate.skipped)),
            ]

        second = ("hub speed", self._hub) if self._coupled else ("engine torque", self._torque)
        waiting = [name for name, s in (("engine speed", self._speed), second) if not s.received]
        age = 0.0
        if not waiting:
            age = (now_ns - min(self._speed.stamp_ns, second[1].stamp_ns)) * 1e-9
            kv.append(("input_age_s", f"{age:.3f}"))
        result: ChainResult | None = None
        errors = []
        if self._rejected_since_report:
            errors.append(f"rejected {self._rejected_since_report} inputs: {self._last_rejection}")
        if self._coupled:
            rated = p.drive.rated_tensile_load
            kv += [
                ("mode", "coupled"),
                ("rated_tensile_load_N", f"{rated:g}"),
                ("over_rated_s", f"{self._over_rated_s:.6g}"),
                ("stale_partner_ticks", str(self._stale_partner_ticks)),
                ("broken", self._drive.broken),
            ]
            if self._drive.broken:
                errors.append(f"{self._drive.broken}; it carries nothing until ~/reset or a parameter change")
            coupled = self._coupled_state
            if coupled is not None:
                kv.extend(_coupled_values(coupled, self._hub.value))
                result = coupled.result
                # Over the rating at any tick since the last report, or now
                # (a sim clock that stands still steps nothing).
                peak = max(self._over_rated_peak_N, result.tight_tension_N if coupled.over_rated else 0.0)
                if peak > 0.0:
                    errors.append(f"tight span {peak:.6g} N over the rated tensile load of {rated:g} N")
        elif self._state is not None:
            kv.extend(_state_values(self._state))
            result = self._state.result
        warnings = []
        if gate is not None and gate.skipped:
            warnings.append(
                f"lockstep: {gate.skipped} ticks came before this node had stepped the one before "
                "(does the conductor await wheel/wrench?)"
            )
        pose = self._pose
        if pose is not None:
            kv.extend(self._swingarm_values(pose, result))
            sw = p.swingarm
            if pose.taut:
                errors.append(
                    f"chain {'over-taut' if pose.extra_length_m < 0.0 else 'taut'} at swingarm angle "
                    f"{pose.swingarm_angle_rad:.6g} rad: {-pose.extra_length_m * 1000:.3g} mm short of the "
                    f"{pose.center_distance_m * 1000:.2f} mm centre distance"
                )
            elif not sw.clearance_min <= pose.clearance_m <= sw.clearance_max:
                warnings.append(
                    f"clearance {pose.clearance_m * 1000:.3g} mm outside the clearance the fit assumes "
                    f"({sw.clearance_min * 1000:g} to {sw.clearance_max * 1000:g} mm)"
                )
        if result is not None and result.extrapolated:
            warnings.append("outside the fitted envelope: " + "; ".join(result.notes))
        jumps = self._kept.jumps_since_report
        wrong_types = self._input_types.message()
        if errors:
            level, message = ERROR, "; ".join(errors)
        elif wrong_types:
            # Most likely why an input is awaited: say it first.
            level, message = (
                WARN,
                "; ".join([wrong_types] + (["waiting for " + " and ".join(waiting)] if waiting else [])),
            )
        elif waiting:
            level, message = STALE, "waiting for " + " and ".join(waiting)
        elif lockstep_waits:
            level, message = STALE, "lockstep: waiting for " + " and ".join(lockstep_waits)
        elif jumps:
            level = WARN
            message = f"clock jumped {jumps[-1]}: not integrated ({len(jumps)} jump(s) in the last report)"
        elif age > cfg.input_timeout:
            fading = cfg.stale_input_action == "fade" and not self._coupled  # no input torque to fade
            action = "fading the torque to zero" if fading else "holding them"
            level, message = WARN, f"inputs stale ({age:.2f} s > {cfg.input_timeout:g} s): {action}"
        elif warnings:
            level, message = WARN, "; ".join(warnings)
        else:
            level, message = OK, "running"
        return DiagnosticStatus(
            level=level,
            name=f"{self.get_name()}: model",
            message=message,
            hardware_id=hardware,
            values=[KeyValue(key=k, value=v) for k, v in kv],
        )

    def _swingarm_values(self, pose: SwingarmPose, result: ChainResult | None) -> list[tuple[str, str]]:
        kv = [
            ("swingarm_angle_rad", f"{pose.swingarm_angle_rad:.6g}"),
            ("swingarm_angle_source", self._swingarm_source or "swingarm.angle"),
            ("center_distance_m", f"{pose.center_distance_m:.6g}"),
            ("extra_length_m", f"{pose.extra_length_m:.6g}"),
            ("clearance_m", f"{pose.clearance_m:.6g}"),
        ]
        if result is not None:
            fx, fz, moment, axle_moment = pose.loads(*_span_tensions(result))
            kv += [
                ("axle_force_x_N", f"{fx:.6g}"),
                ("axle_force_z_N", f"{fz:.6g}"),
                ("moment_about_pivot_Nm", f"{moment:.6g}"),
                ("axle_force_moment_about_pivot_Nm", f"{axle_moment:.6g}"),
            ]
        if self._coupled:
            kv.append(("lash_m", f"{self._drive.lash_m:.6g}"))
        return kv


def _span_tensions(r: ChainResult) -> tuple[float, float]:
    """(upper, lower) span tensions, N: the upper span is the tight one in
    drive (driving torque >= 0), the lower one under engine braking."""
    if r.torque_Nm >= 0.0:
        return r.tight_tension_N, r.slack_tension_N
    return r.slack_tension_N, r.tight_tension_N


def _state_values(state: ChainState) -> list[tuple[str, str]]:
    r: ChainResult = state.result
    return [
        ("speed_rad_s", f"{r.speed_rad_s:.6g}"),
        ("torque_Nm", f"{r.torque_Nm:.6g}"),
        ("wheel_torque_Nm", f"{state.wheel_torque_Nm:.6g}"),
        ("wheel_speed_rad_s", f"{state.wheel_speed_rad_s:.6g}"),
        ("efficiency", f"{r.efficiency:.6g}"),
        ("tension_efficiency", f"{r.tension_efficiency:.6g}"),
        ("tight_span_tension_N", f"{r.tight_tension_N:.6g}"),
        ("slack_span_tension_N", f"{r.slack_tension_N:.6g}"),
        ("loss_power_W", f"{r.loss_power_W:.6g}"),
        ("energy_in_J", f"{state.energy_in_J:.6g}"),
        ("energy_out_J", f"{state.energy_out_J:.6g}"),
        ("energy_lost_driving_J", f"{state.energy_lost_driving_J:.6g}"),
        ("energy_lost_driven_J", f"{state.energy_lost_driven_J:.6g}"),
        ("extrapolated", str(r.extrapolated).lower()),
        ("limited", str(r.limited).lower()),
        ("notes", "; ".join(r.notes)),
    ]


def _coupled_values(state: CoupledState, hub_speed: float) -> list[tuple[str, str]]:
    r: ChainResult = state.result
    return [
        ("speed_rad_s", f"{r.speed_rad_s:.6g}"),
        ("hub_speed_rad_s", f"{hub_speed:.6g}"),
        ("load_torque_Nm", f"{state.load_torque_Nm:.6g}"),
        ("hub_torque_Nm", f"{state.hub_torque_Nm:.6g}"),
        ("lash_state", LASH_STATES[state.lash_state]),
        ("stretch_m", f"{state.stretch_m:.6g}"),
        ("chain_force_N", f"{state.chain_force_N:.6g}"),
        ("sprocket_speed_rad_s", f"{state.sprocket_speed_rad_s:.6g}"),
        ("cush_twist_rad", f"{state.cush_twist_rad:.6g}"),
        ("efficiency", f"{r.efficiency:.6g}"),
        ("tension_efficiency", f"{r.tension_efficiency:.6g}"),
        ("tight_span_tension_N", f"{r.tight_tension_N:.6g}"),
        ("slack_span_tension_N", f"{r.slack_tension_N:.6g}"),
        ("loss_power_W", f"{r.loss_power_W:.6g}"),
        ("stored_energy_J", f"{state.stored_energy_J:.6g}"),
        ("energy_in_J", f"{state.energy_in_J:.6g}"),
        ("energy_out_J", f"{state.energy_out_J:.6g}"),
        ("energy_lost_driving_J", f"{state.energy_lost_driving_J:.6g}"),
        ("energy_lost_driven_J", f"{state.energy_lost_driven_J:.6g}"),
        ("energy_lost_damping_J", f"{state.energy_lost_damping_J:.6g}"),
        ("energy_lost_cush_J", f"{state.energy_lost_cush_J:.6g}"),
        ("energy_lost_break_J", f"{state.energy_lost_break_J:.6g}"),
        ("extrapolated", str(r.extrapolated).lower()),
        ("limited", str(r.limited).lower()),
        ("notes", "; ".join(r.notes)),
    ]


def _share_params_dir() -> str:
    return os.path.dirname(default_params_file())


HELP = """usage: ros2 run chain_drive chain_drive_node [--ros-args ...]

Simulates a roller-chain final drive, stepped at rate_hz on the node's clock
(use_sim_time follows /clock), or with lockstep:=true once per /clock tick for
a conductor (chain-bag play --lockstep).  Outputs are stamped with the
simulation's time.  drive.mode (read-only: fixed at start-up) picks the
causality:
  kinematic (default)  engine speed and torque in, the wheel side out
  coupled              engine speed and hub speed in, the compliant chain's
                       torque on each side out (engine load, hub torque)

Inputs (relative names; remap or namespace as usual):      mode
  engine/speed        std_msgs/Float64            rad/s                 both
  engine/twist        geometry_msgs/TwistStamped  angular.<axis>, rad/s both
  engine/joint_state  sensor_msgs/JointState      engine_joint's        both
                      velocity (and effort in kinematic mode)
  engine/torque       std_msgs/Float64            N*m                   kinematic
  engine/wrench       geometry_msgs/WrenchStamped torque.<axis>, N*m    kinematic
  hub/speed           std_msgs/Float64            rad/s                 coupled
  hub/twist           geometry_msgs/TwistStamped  angular.<axis>, rad/s coupled
  hub/joint_state     sensor_msgs/JointState      hub_joint's velocity  coupled
  swingarm/angle      std_msgs/Float64            swingarm angle, rad   swingarm.enabled
  swingarm/joint_state sensor_msgs/JointState     swingarm_joint's      swingarm.enabled
                      position, rad (about +y, 0 = rearwards, positive raises the axle)
Outputs:
  wheel/torque, wheel/speed                       Float64, N*m and rad/s  both
                                                  (coupled: hub torque, the hub speed input)
  wheel/wrench, wheel/twist                       stamped, frame wheel_frame_id  both
  chain/efficiency, chain/tension_efficiency      fractions               both
  chain/tight_span_tension, chain/slack_span_tension   N                  both
  chain/loss_power                                W                       both
  /diagnostics                                    1 Hz, '<node>: model'   both
  wheel/joint_state                               wheel_joint's position, velocity, effort  kinematic
  engine/load_torque                              Float64, N*m: the chain's load on the engine  coupled
  engine/load_wrench                              stamped, frame engine_frame_id  coupled
  chain/stretch, chain/force                      Float64, m and N        coupled
  chain/axle_wrench                               stamped, frame swingarm_frame_id (the pivot):  swingarm.enabled
                                                  the chain's force on the rear axle (force.x, force.z)
                                                  and its moment about the pivot (torque.y)
  chain/center_distance, chain/clearance          Float64, m              swingarm.enabled
                                                  (coupled: the lash is the chain's extra length)
Service:
  ~/reset             std_srvs/Trigger   back to rest, energy totals zero; repairs a broken chain
                                         (coupled: it breaks above twice drive.rated_tensile_load)
In lockstep wheel/wrench is each tick's last output (a conductor awaits it); in
coupled mode the node takes its speeds from the stamped inputs only
(engine/twist or engine/joint_state, hub/twist or hub/joint_state) and waits
for those stamped with the tick before.

Defaults are the spec table's (params/chain_drive.yaml is a copy of them);
--params-file and -p override them.  Parameters (ros2 param describe shows units and ranges):
"""


def _help() -> str:
    lines = [HELP]
    for name, spec in ALL_SPECS.items():
        unit = f" [{spec.unit}]" if spec.unit else ""
        ro = " (read-only)" if spec.read_only else ""
        lines.append(f"  {name}{unit}{ro}: {spec.description}")
    return "\n".join(lines) + "\n"


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    own = user_args(argv)
    if "-h" in own or "--help" in own:
        sys.stdout.write(_help())
        return 0
    files = params_files(argv)
    return run_node(NODE_NAME, lambda: ChainDriveNode(params_files=files), argv)


if __name__ == "__main__":
    sys.exit(main())
