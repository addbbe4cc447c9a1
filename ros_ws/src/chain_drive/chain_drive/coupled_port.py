"""The coupled drive mode: engine and hub speed in, the compliant chain's
torque on each side out (chain_model_py.coupled)."""

from __future__ import annotations

from typing import ClassVar

from builtin_interfaces.msg import Time
from chain_model_py.coupled import LASH_STATES, CoupledDrive, CoupledState
from chain_model_py.model import ChainResult
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.publisher import Publisher
from std_msgs.msg import Float64

from chain_model_py import ChainModel

from .diagnostics import Findings
from .drive_port import WheelOutputs, flag_values, input_findings, result_values
from .held import HeldInput
from .ros_params import NodeConfig
from .sim import SimulationNode, StampedInput, Step


class CoupledPort:
    """The partners' stamped speeds in (engine/twist or engine/joint_state,
    hub/twist or hub/joint_state), served as they come so that their
    arrival can start a tick that waits for them; out of lockstep also the
    unstamped engine/speed and hub/speed.  The engine's load torque and the
    hub's torque out.  Dynamic: a late tick integrates a bounded step."""

    mode: ClassVar[str] = "coupled"
    startup_note: ClassVar[str] = ", coupled drive"
    """Said in the start-up line."""
    dynamic: ClassVar[bool] = True

    def __init__(self, node: SimulationNode, config: NodeConfig, model: ChainModel) -> None:
        self._node = node
        self._config = config
        self._model = model
        self._drive = CoupledDrive(model)
        self._state: CoupledState | None = None
        self._over_rated_s = 0.0
        self._over_rated_peak_N = 0.0
        """The highest tight-span tension over the rated load since the last report (0: none)."""
        self.speed = self._speed_input("engine")
        self.hub = self._speed_input("hub")
        self.wheel = wheel = WheelOutputs(node)
        # In coupled mode the wheel's angle is the vehicle model's own state.
        self._load = node.outputs.add(Float64, "engine/load_torque")
        self._load_wrench = node.outputs.add(WrenchStamped, "engine/load_wrench")
        self._stretch = node.outputs.add(Float64, "chain/stretch")
        self._force = node.outputs.add(Float64, "chain/force")
        self.always = frozenset((wheel.wrench, self._load_wrench))
        self.configure(config)

    def _speed_input(self, side: str) -> HeldInput:
        """A partner's speed: its stamped answers awaited; only stamped
        speeds can say which tick they answer, so none else in lockstep."""
        node = self._node
        topic = f"{side}/speed"

        def check(value: float) -> str | None:
            return self._model.speed_error(value)

        if node.ticker.lockstep:
            held = HeldInput(topic, 0.0, check)
        else:
            held = node.inputs.float_input(topic, 0.0, check, polled=True)
        stamped = StampedInput(f"{side}/twist or {side}/joint_state")
        node.inputs.vector_input(TwistStamped, f"{side}/twist", 1, held, stamped)
        joint = self._engine_joint if side == "engine" else self._hub_joint
        node.inputs.joint_input(f"{side}/joint_state", joint, {"velocity": held}, stamped)
        return held

    def _engine_joint(self) -> str:
        return self._config.engine_joint

    def _hub_joint(self) -> str:
        return self._config.hub_joint

    def configure(self, config: NodeConfig) -> None:
        self._config = config
        self.wheel.configure(config)
        self._m_load_wrench = WrenchStamped()
        self._m_load_wrench.header.frame_id = config.engine_frame_id

    def set_model(self, model: ChainModel) -> None:
        self._model = model
        self._drive.set_model(model)

    def set_lash(self, extra_length_m: float | None) -> None:
        self._drive.set_lash(extra_length_m)

    @property
    def lash_m(self) -> float | None:
        return self._drive.lash_m

    def before_tick(self) -> bool:
        """Whether each speed from a stamped source carries the last tick's
        stamp or a later one (an unstamped source cannot say: never waited for)."""
        kept = self._node.ticker.time
        last = kept.time_ns if kept.last_ns is not None else 0
        return all(s.header_ns == 0 or s.header_ns >= last for s in (self.speed, self.hub))

    def step(self, step: Step, now_ns: int) -> ChainResult | None:
        """Both speeds are held when stale: there is no input torque to fade.
        On the own clock a late tick (one that waited for the partners, or
        a stalled host's) is stepped as LATE_STEP_PERIODS periods
        (steps.SimulationTime), which the paced models follow through the
        stamps; integrated on the held speeds, a gap would stretch the chain
        by their last difference times the gap."""
        if not (self._node.ticker.lockstep or (self.speed.received and self.hub.received)):
            return None
        try:
            state = self._drive.step(step.dt_s, self.speed.value, self.hub.value)
        except (ValueError, ArithmeticError) as exc:  # the second: the cush drive's root, not expected
            self._node.reject("held input", str(exc))
            return None
        self._state = state
        if state.over_rated:
            # Counted on the simulation's time, like the energy: a jump adds nothing.
            self._over_rated_s += step.dt_s
            self._over_rated_peak_N = max(self._over_rated_peak_N, state.result.tight_tension_N)
        return state.result

    @property
    def result(self) -> ChainResult | None:
        return None if self._state is None else self._state.result

    def answer_torque(self) -> float:
        return 0.0 if self._state is None else self._state.hub_torque_Nm

    def publish(self, stamp: Time, active: frozenset[Publisher]) -> None:
        state = self._state
        if not active or state is None:
            return
        wheel = self.wheel
        hub_speed = self.hub.value
        own = (
            (self._load, state.load_torque_Nm),
            (wheel.torque, state.hub_torque_Nm),
            (wheel.speed, hub_speed),
            (self._stretch, state.stretch_m),
            (self._force, state.chain_force_N),
        )
        wheel.publish_floats(active, own, state.result)
        wheel.publish_twist(active, stamp, hub_speed)
        if self._load_wrench in active:
            w = self._m_load_wrench
            w.header.stamp = stamp
            setattr(w.wrench.torque, self._config.axis, state.load_torque_Nm)
            self._load_wrench.publish(w)

    def reset(self) -> None:
        self._drive.reset()
        self._state = None
        self._over_rated_s = 0.0
        self._over_rated_peak_N = 0.0

    def findings(self, now_ns: int) -> Findings:
        """Broken, or over the rated tensile load at any tick since the last
        report, or now (a sim clock that stands still steps nothing)."""
        found = input_findings((("engine speed", self.speed), ("hub speed", self.hub)), self._config, now_ns, False)
        rated = self._model.params.drive.rated_tensile_load
        broken = self._drive.broken
        found.kv += [
            ("mode", "coupled"),
            ("rated_tensile_load_N", f"{rated:g}"),
            ("over_rated_s", f"{self._over_rated_s:.6g}"),
            ("stale_partner_ticks", str(self._node.ticker.stale_partner_ticks)),
            ("broken", broken),
        ]
        if broken:
            found.errors.append(f"{broken}; it carries nothing until ~/reset or a parameter change")
        state = self._state
        if state is not None:
            found.kv.extend(coupled_values(state, self.hub.value))
            peak = max(self._over_rated_peak_N, state.result.tight_tension_N if state.over_rated else 0.0)
            if peak > 0.0:
                found.errors.append(f"tight span {peak:.6g} N over the rated tensile load of {rated:g} N")
        return found

    def report_done(self) -> None:
        self._over_rated_peak_N = 0.0


def coupled_values(state: CoupledState, hub_speed: float) -> list[tuple[str, str]]:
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
        *result_values(r),
        ("stored_energy_J", f"{state.stored_energy_J:.6g}"),
        ("energy_in_J", f"{state.energy_in_J:.6g}"),
        ("energy_out_J", f"{state.energy_out_J:.6g}"),
        ("energy_lost_driving_J", f"{state.energy_lost_driving_J:.6g}"),
        ("energy_lost_driven_J", f"{state.energy_lost_driven_J:.6g}"),
        ("energy_lost_damping_J", f"{state.energy_lost_damping_J:.6g}"),
        ("energy_lost_cush_J", f"{state.energy_lost_cush_J:.6g}"),
        ("energy_lost_break_J", f"{state.energy_lost_break_J:.6g}"),
        *flag_values(r),
    ]
