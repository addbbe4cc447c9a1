"""``chain_drive_node``: the chain drive in a ROS 2 graph.

The node converts messages to numbers and back, owns the timer, the
parameters, QoS and diagnostics, and leaves every equation to
chain_model_py.  See ``chain_drive_node --help`` for topics and parameters.
"""

from __future__ import annotations

import array
import gc
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from chain_model_py.model import ChainResult
from chain_model_py.parameters import PARAMETER_SPECS
from chain_model_py.paramfile import load_yaml
from chain_model_py.simulator import ChainState
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from chain_model_py import ChainModel, ChainParams, ChainSimulator, ParameterError, ParameterFileError

from .ros_params import (
    ALL_SPECS,
    NODE_NAME,
    NODE_SPECS,
    default_params_file,
    descriptor,
    installed_defaults,
    to_ros_value,
)

SET_KEYS = ("driving_teeth", "driven_teeth", "chain_links")
OK, WARN, ERROR, STALE = (bytes([level]) for level in (0, 1, 2, 3))
RCLError = _rclpy.RCLError


class StartupError(Exception):
    """The node cannot start: a parameter or file is invalid.  One line."""


@dataclass(frozen=True)
class NodeConfig:
    """The node's own parameters, validated."""

    rate_hz: float
    input_timeout: float
    stale_input_action: str
    stale_fade_time: float
    axis: str
    engine_joint: str
    wheel_joint: str
    wheel_frame_id: str
    qos_profile: str
    qos_depth: int

    @classmethod
    def from_values(cls, values: dict[str, Any]) -> NodeConfig:
        return cls(**{name: spec.check(values[name]) for name, spec in NODE_SPECS.items()})  # type: ignore[arg-type]


class HeldSignal:
    """The latest accepted sample of an input and when it arrived (node clock, ns)."""

    __slots__ = ("received", "stamp_ns", "value")

    def __init__(self) -> None:
        self.value = 0.0
        self.stamp_ns = 0
        self.received = False

    def hold(self, value: float, stamp_ns: int) -> None:
        self.value = value
        self.stamp_ns = stamp_ns
        self.received = True


def _plain(value: Any) -> Any:
    """rclpy hands arrays back as array.array; the model wants sequences."""
    return list(value) if isinstance(value, array.array | tuple) else value


def _stamp(now_ns: int) -> Time:
    return Time(sec=now_ns // 1_000_000_000, nanosec=now_ns % 1_000_000_000)


class ChainDriveNode(Node):
    """Engine speed and torque in; wheel torque, speed, tensions, losses and
    diagnostics out, stepped on a timer of the node's clock."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        try:
            defaults = installed_defaults()
        except (ParameterFileError, OSError, KeyError) as exc:
            raise StartupError(f"installed defaults ({default_params_file()}): {exc}") from None
        unknown = sorted(set(self._parameter_overrides) - set(ALL_SPECS) - {"use_sim_time"})
        for name in unknown:
            self.get_logger().warning(f"ignoring unknown parameter '{name}'")
        for name, spec in ALL_SPECS.items():
            try:
                self.declare_parameter(name, to_ros_value(spec, defaults[name]), descriptor(spec))
            except (InvalidParameterTypeException, InvalidParameterValueException, ParameterException) as exc:
                raise StartupError(f"parameter '{name}': {exc}") from None
        values = {name: _plain(self.get_parameter(name).value) for name in ALL_SPECS}
        overridden = set(self._parameter_overrides)
        if overridden & set(SET_KEYS) and "sprocket_set" not in overridden and values["sprocket_set"]:
            # -p driving_teeth:=17 alone means custom sprockets, as in ChainParams.with_values.
            values["sprocket_set"] = ""
            self.set_parameters([Parameter("sprocket_set", value="")])
        try:
            params, config = self._validate(values)
            model = ChainModel(params)
        except (ParameterError, ValueError) as exc:
            raise StartupError(str(exc)) from None
        self._values = values
        self._config = config
        self._sim = ChainSimulator(model)
        self._pending: tuple[dict[str, Any], NodeConfig, ChainModel] | None = None
        self._sync_set_parameters(model.params)

        self._speed = HeldSignal()
        self._torque = HeldSignal()
        self._rejected: dict[str, int] = {}
        self._rejected_since_report = 0
        self._last_rejection = ""
        self._ticks = 0
        self._clock_jumps = 0
        self._last_tick_ns: int | None = None
        self._state: ChainState | None = None
        self._time: Clock = self.get_clock()

        qos: QoSProfile | int = qos_profile_sensor_data if config.qos_profile == "sensor_data" else config.qos_depth
        self._make_inputs(qos)
        self._make_outputs(qos)
        self.add_pre_set_parameters_callback(self._on_pre_set)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._on_post_set)
        self._timer = self.create_timer(1.0 / config.rate_hz, self._tick)
        # Diagnostics keep their 1 Hz on the steady clock even when sim time stands still.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_timer = self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self._active_timer = self.create_timer(0.1, self._refresh_active, clock=steady)
        p = model.params
        self.get_logger().info(
            f"{p.driving_teeth}/{p.driven_teeth} sprockets ({self._set_label(p)}), {config.rate_hz:g} Hz, "
            f"qos {config.qos_profile}"
        )

    # -- inputs --------------------------------------------------------------

    def _make_inputs(self, qos: QoSProfile | int) -> None:
        self.create_subscription(Float64, "engine/speed", self._on_speed_msg, qos)
        self.create_subscription(Float64, "engine/torque", self._on_torque_msg, qos)
        self.create_subscription(TwistStamped, "engine/twist", self._on_twist, qos)
        self.create_subscription(WrenchStamped, "engine/wrench", self._on_wrench, qos)
        self.create_subscription(JointState, "engine/joint_state", self._on_joint_state, qos)

    def _on_speed_msg(self, msg: Float64) -> None:
        self._on_speed("engine/speed", msg.data)

    def _on_torque_msg(self, msg: Float64) -> None:
        self._on_torque("engine/torque", msg.data)

    def _on_twist(self, msg: TwistStamped) -> None:
        self._on_speed("engine/twist", getattr(msg.twist.angular, self._config.axis))

    def _on_wrench(self, msg: WrenchStamped) -> None:
        self._on_torque("engine/wrench", getattr(msg.wrench.torque, self._config.axis))

    def _accept(self, topic: str, value: float, signal: HeldSignal, check: Callable[[float], str | None]) -> None:
        error = check(value)
        if error is not None:
            self._reject(topic, error)
            return
        signal.hold(value, self._time.now().nanoseconds)

    def _on_speed(self, topic: str, value: float) -> None:
        self._accept(topic, value, self._speed, self._sim.model.speed_error)

    def _on_torque(self, topic: str, value: float) -> None:
        self._accept(topic, value, self._torque, self._sim.model.torque_error)

    def _on_joint_state(self, msg: JointState) -> None:
        topic = "engine/joint_state"
        name = self._config.engine_joint
        if name:
            if name not in msg.name:
                self._reject(topic, f"no joint '{name}' in the message")
                return
            i = list(msg.name).index(name)
        else:
            i = 0
        if i < len(msg.velocity):
            self._on_speed(topic, msg.velocity[i])
        if i < len(msg.effort):
            self._on_torque(topic, msg.effort[i])
        if i >= len(msg.velocity) and i >= len(msg.effort):
            self._reject(topic, "message has neither velocity nor effort for the joint")

    def _reject(self, topic: str, reason: str) -> None:
        self._rejected[topic] = self._rejected.get(topic, 0) + 1
        self._rejected_since_report += 1
        self._last_rejection = f"{topic}: {reason}"
        self.get_logger().warning(f"rejected {self._last_rejection}", throttle_duration_sec=1.0)

    # -- the step ------------------------------------------------------------

    def _tick(self) -> None:
        now_ns = self._time.now().nanoseconds
        last = self._last_tick_ns
        self._last_tick_ns = now_ns
        if last is None:
            dt = 0.0
        elif now_ns < last:
            # Sim time restarted (a bag looped): step nothing across the jump.
            self._clock_jumps += 1
            dt = 0.0
        else:
            dt = (now_ns - last) * 1e-9
        if not (self._speed.received and self._torque.received):
            return
        torque = self._torque.value
        cfg = self._config
        if cfg.stale_input_action == "fade":
            age = (now_ns - min(self._speed.stamp_ns, self._torque.stamp_ns)) * 1e-9
            if age > cfg.input_timeout:
                torque *= max(0.0, 1.0 - (age - cfg.input_timeout) / cfg.stale_fade_time)
        try:
            state = self._sim.step(dt, self._speed.value, torque)
        except ValueError as exc:
            # A held input the current limits no longer allow.
            self._reject("held input", str(exc))
            return
        self._state = state
        self._ticks += 1
        try:
            self._publish(state, now_ns)
        except RCLError:
            if self.context.ok():
                raise
            # Shut down by a signal between the tick's start and its publishing.

    def _make_outputs(self, qos: QoSProfile | int) -> None:
        pub = self.create_publisher
        self._p_torque = pub(Float64, "wheel/torque", qos)
        self._p_speed = pub(Float64, "wheel/speed", qos)
        self._p_wrench = pub(WrenchStamped, "wheel/wrench", qos)
        self._p_twist = pub(TwistStamped, "wheel/twist", qos)
        self._p_joint = pub(JointState, "wheel/joint_state", qos)
        self._p_eff = pub(Float64, "chain/efficiency", qos)
        self._p_eff_t = pub(Float64, "chain/tension_efficiency", qos)
        self._p_tight = pub(Float64, "chain/tight_span_tension", qos)
        self._p_slack = pub(Float64, "chain/slack_span_tension", qos)
        self._p_loss = pub(Float64, "chain/loss_power", qos)
        self._p_diag = pub(DiagnosticArray, "/diagnostics", 10)
        self._outputs = (
            self._p_torque,
            self._p_speed,
            self._p_wrench,
            self._p_twist,
            self._p_joint,
            self._p_eff,
            self._p_eff_t,
            self._p_tight,
            self._p_slack,
            self._p_loss,
        )
        self._active: frozenset[Any] = frozenset()
        # Messages are filled in place each tick; publish() serialises at once.
        self._m = Float64()
        self._make_stamped(self._config)

    def _make_stamped(self, config: NodeConfig) -> None:
        """Fresh stamped messages for the configured frame, joint and axis:
        a reused message would keep the last value on an axis left behind."""
        self._m_wrench = WrenchStamped()
        self._m_wrench.header.frame_id = config.wheel_frame_id
        self._m_twist = TwistStamped()
        self._m_twist.header.frame_id = config.wheel_frame_id
        self._m_joint = JointState(name=[config.wheel_joint])

    def _refresh_active(self) -> None:
        """Note which outputs have subscribers: a write to a topic nobody
        reads costs as much as the step itself.  A new subscriber is served
        within a tenth of a second."""
        self._active = frozenset(p for p in self._outputs if p.get_subscription_count() > 0)

    def _publish(self, state: ChainState, now_ns: int) -> None:
        active = self._active
        if not active:
            return
        r = state.result
        m = self._m
        for publisher, value in (
            (self._p_torque, state.wheel_torque_Nm),
            (self._p_speed, state.wheel_speed_rad_s),
            (self._p_eff, r.efficiency),
            (self._p_eff_t, r.tension_efficiency),
            (self._p_tight, r.tight_tension_N),
            (self._p_slack, r.slack_tension_N),
            (self._p_loss, r.loss_power_W),
        ):
            if publisher in active:
                m.data = value
                publisher.publish(m)
        stamp = _stamp(now_ns)
        axis = self._config.axis
        if self._p_wrench in active:
            w = self._m_wrench
            w.header.stamp = stamp
            setattr(w.wrench.torque, axis, state.wheel_torque_Nm)
            self._p_wrench.publish(w)
        if self._p_twist in active:
            t = self._m_twist
            t.header.stamp = stamp
            setattr(t.twist.angular, axis, state.wheel_speed_rad_s)
            self._p_twist.publish(t)
        if self._p_joint in active:
            j = self._m_joint
            j.header.stamp = stamp
            j.position = [state.driven_angle_rad]
            j.velocity = [state.wheel_speed_rad_s]
            j.effort = [state.wheel_torque_Nm]
            self._p_joint.publish(j)

    # -- parameters ------------------------------------------------------------

    def _validate(self, values: dict[str, Any]) -> tuple[ChainParams, NodeConfig]:
        core = {name: values[name] for name in PARAMETER_SPECS}
        params = ChainParams.from_values(core, source="parameters", base_dir=_share_params_dir())
        return params, NodeConfig.from_values(values)

    def _on_pre_set(self, parameters: list[Parameter]) -> list[Parameter]:
        """Keep sprocket_set and the teeth in step: naming a set brings its
        teeth and links along; changing teeth alone leaves the set."""
        names = {p.name for p in parameters}
        if "sprocket_set" in names:
            chosen = next(p.value for p in parameters if p.name == "sprocket_set")
            by_name = {s.name: s for s in self._sim.model.params.sprocket_sets}
            if chosen in by_name and not names & {f"sprocket_sets.{k}" for k in ("names", *SET_KEYS)}:
                s = by_name[chosen]
                for key in SET_KEYS:
                    if key not in names:
                        parameters.append(Parameter(key, value=getattr(s, key)))
        elif names & set(SET_KEYS) and self._values["sprocket_set"]:
            current = self._sim.model.params
            if any(p.value != getattr(current, p.name) for p in parameters if p.name in SET_KEYS):
                parameters.append(Parameter("sprocket_set", value=""))
        return parameters

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate the change as a whole; build the new model now, so that
        applying it between ticks cannot fail."""
        self._pending = None
        values = dict(self._values)
        for p in parameters:
            if p.name not in ALL_SPECS:
                return SetParametersResult(successful=False, reason=f"{p.name}: not a parameter of {NODE_NAME}")
            values[p.name] = _plain(p.value)
        try:
            params, config = self._validate(values)
            explicit = {p.name: p.value for p in parameters if p.name in SET_KEYS}
            for key, value in explicit.items():
                if value != getattr(params, key):
                    return SetParametersResult(
                        successful=False,
                        reason=f"{key}={value} contradicts sprocket_set '{params['sprocket_set']}' "
                        f"({getattr(params, key)}); set sprocket_set to '' for custom sprockets",
                    )
            model = ChainModel(params)
        except (ParameterError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (values, config, model)
        return SetParametersResult(successful=True)

    def _on_post_set(self, parameters: list[Parameter]) -> None:
        if self._pending is None:
            return
        values, config, model = self._pending
        self._pending = None
        self._values = values
        self._config = config
        self._make_stamped(config)
        self._sim.set_model(model)
        p = model.params
        self.get_logger().info(f"now {p.driving_teeth}/{p.driven_teeth} sprockets ({self._set_label(p)})")

    def _sync_set_parameters(self, params: ChainParams) -> None:
        """Show the teeth and links the chosen set resolved to."""
        stale = [Parameter(k, value=getattr(params, k)) for k in SET_KEYS if self._values[k] != getattr(params, k)]
        if stale:
            self.set_parameters(stale)
            for p in stale:
                self._values[p.name] = p.value

    @staticmethod
    def _set_label(p: ChainParams) -> str:
        return f"set {p['sprocket_set']}" if p["sprocket_set"] else "custom"

    # -- diagnostics -------------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        now_ns = self._time.now().nanoseconds
        status = self.diagnostic_status(now_ns)
        arr = DiagnosticArray()
        arr.header.stamp = _stamp(now_ns)
        arr.status = [status]
        try:
            self._p_diag.publish(arr)
        except RCLError:
            if self.context.ok():
                raise
        self._rejected_since_report = 0

    def diagnostic_status(self, now_ns: int) -> DiagnosticStatus:
        p = self._sim.model.params
        cfg = self._config
        hardware = str(p["sprocket_set"]) or f"custom {p.driving_teeth}/{p.driven_teeth}"
        kv: list[tuple[str, str]] = [
            ("sprocket_set", str(p["sprocket_set"])),
            ("driving_teeth", str(p.driving_teeth)),
            ("driven_teeth", str(p.driven_teeth)),
            ("ticks", str(self._ticks)),
            ("rejected_total", str(sum(self._rejected.values()))),
            *((f"rejected {topic}", str(n)) for topic, n in sorted(self._rejected.items())),
            ("last_rejection", self._last_rejection),
            ("clock_jumps_back", str(self._clock_jumps)),
            ("stale_input_action", cfg.stale_input_action),
        ]
        waiting = [
            name for name, s in (("engine speed", self._speed), ("engine torque", self._torque)) if not s.received
        ]
        age = 0.0
        if not waiting:
            age = (now_ns - min(self._speed.stamp_ns, self._torque.stamp_ns)) * 1e-9
            kv.append(("input_age_s", f"{age:.3f}"))
        state = self._state
        if state is not None:
            kv.extend(_state_values(state))
        if self._rejected_since_report:
            level, message = ERROR, f"rejected {self._rejected_since_report} inputs: {self._last_rejection}"
        elif waiting:
            level, message = STALE, "waiting for " + " and ".join(waiting)
        elif age > cfg.input_timeout:
            action = "holding them" if cfg.stale_input_action == "hold" else "fading the torque to zero"
            level, message = WARN, f"inputs stale ({age:.2f} s > {cfg.input_timeout:g} s): {action}"
        elif state is not None and state.result.extrapolated:
            level, message = WARN, "outside the fitted envelope: " + "; ".join(state.result.notes)
        else:
            level, message = OK, "running"
        return DiagnosticStatus(
            level=level,
            name=f"{self.get_name()}: model",
            message=message,
            hardware_id=hardware,
            values=[KeyValue(key=k, value=v) for k, v in kv],
        )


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


def _share_params_dir() -> str:
    return os.path.dirname(default_params_file())


HELP = """usage: ros2 run chain_drive chain_drive_node [--ros-args ...]

Simulates a roller-chain final drive: subscribes to the engine (driving
sprocket) speed and torque, steps the chain model at rate_hz on the node's
clock (use_sim_time follows /clock) and publishes the wheel side.

Inputs (relative names; remap or namespace as usual):
  engine/speed        std_msgs/Float64            rad/s
  engine/torque       std_msgs/Float64            N*m
  engine/twist        geometry_msgs/TwistStamped  angular.<axis>, rad/s
  engine/wrench       geometry_msgs/WrenchStamped torque.<axis>, N*m
  engine/joint_state  sensor_msgs/JointState      velocity and effort of engine_joint
Outputs:
  wheel/torque, wheel/speed                       std_msgs/Float64, N*m and rad/s
  wheel/wrench, wheel/twist                       stamped, frame wheel_frame_id
  wheel/joint_state                               position, velocity, effort of wheel_joint
  chain/efficiency, chain/tension_efficiency      fractions
  chain/tight_span_tension, chain/slack_span_tension   N
  chain/loss_power                                W
  /diagnostics                                    1 Hz, status '<node>: model'

Defaults come from the installed params/chain_drive.yaml; --params-file and
-p override them.  Parameters (ros2 param describe shows units and ranges):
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
    user_args = argv[1 : argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "-h" in user_args or "--help" in user_args:
        sys.stdout.write(_help())
        return 0
    try:
        # rcl's own parse error is a paragraph; say it in one line first.
        for i, arg in enumerate(argv[:-1]):
            if arg == "--params-file":
                load_yaml(argv[i + 1])
    except ParameterFileError as exc:
        print(f"{NODE_NAME}: cannot start: {exc}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv)
    except Exception as exc:  # rclpy raises RCLError subclasses for bad --ros-args or parameter files
        print(f"{NODE_NAME}: cannot start: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    try:
        node = ChainDriveNode()
    except StartupError as exc:
        print(f"{NODE_NAME}: cannot start: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    # The events executor holds a 1 kHz timer far better than the default
    # one; its spin() does not return on SIGINT/SIGTERM, spin_once() does.
    executor = EventsExecutor()
    executor.add_node(node)
    # Everything allocated so far lives as long as the node: keep it out of
    # the collector's way, so that collections stay short at 1 kHz.
    gc.collect()
    gc.freeze()
    ok = node.context.ok
    spin_once = executor.spin_once
    try:
        while ok():
            spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
