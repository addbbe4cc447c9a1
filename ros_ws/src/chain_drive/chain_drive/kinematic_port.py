"""The kinematic drive mode: engine speed and torque in, the wheel side out
(chain_model_py.simulator)."""

from __future__ import annotations

from typing import ClassVar

from builtin_interfaces.msg import Time
from chain_model_py.model import ChainResult
from chain_model_py.simulator import ChainState
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState

from chain_model_py import ChainModel, ChainSimulator

from .diagnostics import Findings
from .drive_port import WheelOutputs, flag_values, input_findings, result_values
from .ros_params import NodeConfig
from .sim import SimulationNode, Step


class KinematicPort:
    """Engine speed (engine/speed, engine/twist, engine/joint_state's
    velocity) and torque (engine/torque, engine/wrench, its effort) in; the
    wheel's torque, speed and angle out.  Static: any step is integrated."""

    mode: ClassVar[str] = "kinematic"
    startup_note: ClassVar[str] = ""
    """Said in the start-up line."""
    dynamic: ClassVar[bool] = False

    def __init__(self, node: SimulationNode, config: NodeConfig, model: ChainModel) -> None:
        self._node = node
        self._config = config
        self._model = model
        self._sim = ChainSimulator(model)
        self._state: ChainState | None = None
        self.speed = node.inputs.float_input("engine/speed", 0.0, self._speed_error, polled=True)
        self.torque = node.inputs.float_input("engine/torque", 0.0, self._torque_error, polled=True)
        node.inputs.vector_input(TwistStamped, "engine/twist", 1, self.speed)
        node.inputs.vector_input(WrenchStamped, "engine/wrench", 1, self.torque)
        node.inputs.joint_input(
            "engine/joint_state", lambda: self._config.engine_joint, {"velocity": self.speed, "effort": self.torque}
        )
        self.wheel = WheelOutputs(node)
        self._joint = node.outputs.add(JointState, "wheel/joint_state")
        self.always = frozenset((self.wheel.wrench,))
        self.configure(config)

    def _speed_error(self, value: float) -> str | None:
        return self._model.speed_error(value)  # the current model's limits

    def _torque_error(self, value: float) -> str | None:
        return self._model.torque_error(value)

    def configure(self, config: NodeConfig) -> None:
        self._config = config
        self.wheel.configure(config)
        self._m_joint = JointState(name=[config.wheel_joint])

    def set_model(self, model: ChainModel) -> None:
        self._model = model
        self._sim.set_model(model)

    def set_lash(self, extra_length_m: float | None) -> None:
        """The kinematic chain has no lash."""

    @property
    def lash_m(self) -> float | None:
        return None

    def before_tick(self) -> bool:
        return True

    def step(self, step: Step, now_ns: int) -> ChainResult | None:
        """The torque fades to zero over stale_fade_time once the inputs are
        stale, with stale_input_action 'fade'."""
        speed, held_torque = self.speed, self.torque
        # In lockstep an input that has not come yet is 0, as chain-bag replay holds it.
        if not (self._node.ticker.lockstep or (speed.received and held_torque.received)):
            return None
        torque = held_torque.value
        cfg = self._config
        if cfg.stale_input_action == "fade":
            age = (now_ns - min(speed.stamp_ns, held_torque.stamp_ns)) * 1e-9
            if age > cfg.input_timeout:
                torque *= max(0.0, 1.0 - (age - cfg.input_timeout) / cfg.stale_fade_time)
        try:
            state = self._sim.step(step.dt_s, speed.value, torque)
        except ValueError as exc:
            # A held input the current limits no longer allow.
            self._node.reject("held input", str(exc))
            return None
        self._state = state
        return state.result

    @property
    def result(self) -> ChainResult | None:
        return None if self._state is None else self._state.result

    def answer_torque(self) -> float:
        return 0.0 if self._state is None else self._state.wheel_torque_Nm

    def publish(self, stamp: Time, active: frozenset[Publisher]) -> None:
        state = self._state
        if not active or state is None:
            return
        wheel = self.wheel
        wheel.publish_floats(
            active, ((wheel.torque, state.wheel_torque_Nm), (wheel.speed, state.wheel_speed_rad_s)), state.result
        )
        wheel.publish_twist(active, stamp, state.wheel_speed_rad_s)
        if self._joint in active:
            j = self._m_joint
            j.header.stamp = stamp
            j.position = [state.driven_angle_rad]
            j.velocity = [state.wheel_speed_rad_s]
            j.effort = [state.wheel_torque_Nm]
            self._joint.publish(j)

    def reset(self) -> None:
        self._sim.reset()
        self._state = None

    def findings(self, now_ns: int) -> Findings:
        inputs = (("engine speed", self.speed), ("engine torque", self.torque))
        found = input_findings(inputs, self._config, now_ns, self._config.stale_input_action == "fade")
        if self._state is not None:
            found.kv.extend(state_values(self._state))
        return found

    def report_done(self) -> None:
        """No peaks are kept in this mode."""


def state_values(state: ChainState) -> list[tuple[str, str]]:
    r: ChainResult = state.result
    return [
        ("speed_rad_s", f"{r.speed_rad_s:.6g}"),
        ("torque_Nm", f"{r.torque_Nm:.6g}"),
        ("wheel_torque_Nm", f"{state.wheel_torque_Nm:.6g}"),
        ("wheel_speed_rad_s", f"{state.wheel_speed_rad_s:.6g}"),
        *result_values(r),
        ("energy_in_J", f"{state.energy_in_J:.6g}"),
        ("energy_out_J", f"{state.energy_out_J:.6g}"),
        ("energy_lost_driving_J", f"{state.energy_lost_driving_J:.6g}"),
        ("energy_lost_driven_J", f"{state.energy_lost_driven_J:.6g}"),
        *flag_values(r),
    ]
