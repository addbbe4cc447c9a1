"""``chain_drive_node``: the chain drive in a ROS 2 graph.

The node converts messages to numbers and back, owns the parameters, QoS
and diagnostics, and leaves every equation to chain_model_py; the clock,
the inputs and the outputs' conventions are the simulation-node base's
(chain_drive.sim).  See ``chain_drive_node --help`` for topics and
parameters.
"""

from __future__ import annotations

from . import quiet_start  # noqa: F401  first: a signal during the imports below ends the program quietly

# isort: split
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from builtin_interfaces.msg import Time
from chain_model_py.model import ChainResult
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from std_srvs.srv import Trigger

from .chain_params_adapter import ChainParameters, Pending, set_label, validated
from .coupled_port import CoupledPort
from .drive_port import DrivePort
from .kinematic_port import KinematicPort
from .node_help import help_text
from .polled import MAX_INPUT_SAMPLES_PER_TICK, with_depth
from .ros_params import ALL_SPECS, NODE_NAME, NodeConfig
from .runtime import params_files
from .sim import Findings, SimulationNode, Step, run, set_stamp
from .swingarm_port import SwingarmPort
from .timing import lockstep_qos

PORTS: dict[str, type[KinematicPort] | type[CoupledPort]] = {
    KinematicPort.mode: KinematicPort,
    CoupledPort.mode: CoupledPort,
}
"""The port of each drive.mode."""


class ChainDriveNode(SimulationNode):
    """Engine speed and torque in; wheel torque, speed, tensions, losses and
    diagnostics out, stepped on a timer of the node's clock.  In coupled
    mode (drive.mode, fixed at start-up) engine and hub speed in, the
    chain's torque on each side out.  With swingarm.enabled (switchable at
    runtime) the swingarm angle in as well, and the chain's force on the
    rear axle, the centre distance and the clearance out."""

    # The chain steps its first lockstep tick on the partners' initial
    # states, as the one-process loop does; they publish those without waiting.
    AWAIT_FIRST = True
    # The model is finite for every input the ports accept (test_continuation).
    CHECKS_OUTPUTS = False

    _port: DrivePort
    _swingarm: SwingarmPort

    def __init__(self, params_files: Sequence[str] = (), **kwargs: Any) -> None:
        self._params_files = tuple(params_files)
        # dynamic is the port's, known once declare_specs has read drive.mode.
        super().__init__(NODE_NAME, ALL_SPECS, dynamic=False, **kwargs)

    def declare_specs(self) -> dict[str, Any]:
        """The adapter declares (chain_drive.chain_params_adapter); drive.mode
        is read-only, so the mode, its topics and its stepper stay what they
        are at start-up."""
        self.chain_params = ChainParameters(self, self._params_files)
        self._model, self._config = self.chain_params.declare()
        self.dynamic = PORTS[self._model.params.drive.mode].dynamic
        return self.chain_params.values

    def validate(self, values: Mapping[str, Any]) -> None:
        """Raises ParameterError (a ValueError) naming the parameter."""
        validated(dict(values))

    def configure(self, values: Mapping[str, Any], startup: bool) -> None:
        """At start-up: the QoS, the mode's port and the swingarm's, the reset
        service.  Changes come whole, validated, through :meth:`apply_change`."""
        if not startup:
            return
        config, model = self._config, self._model
        self._set_qos(config)
        self._port = PORTS[model.params.drive.mode](self, config, model)
        self._swingarm = SwingarmPort(self, self._port, config)
        self._swingarm.apply(model.params, self._swingarm.pose_for(model.params))
        self.add_pre_set_parameters_callback(self.chain_params.pre_set)
        self.create_service(Trigger, "~/reset", self._on_reset)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._log_timer = self.create_timer(0.1, self._log_changes, clock=steady)
        p = model.params
        self.get_logger().info(
            f"{p.driving_teeth}/{p.driven_teeth} sprockets ({set_label(p)}), {config.rate_hz:g} Hz, "
            f"qos {config.qos_profile}"
            + (", lockstep" if self.ticker.lockstep else "")
            + self._port.startup_note
            + (", swingarm" if self._swingarm.pose is not None else "")
        )

    def _set_qos(self, config: NodeConfig) -> None:
        """qos_profile and qos_depth (read-only): the inputs keep at most
        MAX_INPUT_SAMPLES_PER_TICK samples; in lockstep the outputs are
        reliable and transient local."""
        sensor = config.qos_profile == "sensor_data"
        qos: QoSProfile | int = qos_profile_sensor_data if sensor else config.qos_depth
        depth = qos_profile_sensor_data.depth if sensor else config.qos_depth
        self.inputs.depth = min(depth, MAX_INPUT_SAMPLES_PER_TICK)
        self.inputs.qos = with_depth(qos, self.inputs.depth)
        self.outputs.qos = lockstep_qos(config.qos_depth) if self.ticker.lockstep else qos

    # -- parameters ------------------------------------------------------------

    def check_change(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate the change as a whole; build the new model now, so that
        applying it between ticks cannot fail."""
        return self.chain_params.check(parameters, self._swingarm.pose_for)

    def apply_change(self, parameters: list[Parameter]) -> None:
        if any(p.name == "use_sim_time" for p in parameters):
            self.ticker.restart_timer()
        pending = self.chain_params.take_pending()
        if pending is not None:
            self._apply(pending)

    def _apply(self, pending: Pending) -> None:
        values, config, model, pose = pending
        self.values = values
        self._config = config
        self.ticker.time.configure(config.max_step, self._late_limit_s())
        self._port.configure(config)
        self._swingarm.configure(config)
        self._model = model
        self._port.set_model(model)
        self._swingarm.apply(model.params, pose)

    def _log_changes(self) -> None:
        self.chain_params.log_changes(self.get_logger(), self._model.params)

    # -- the step ------------------------------------------------------------

    def before_tick(self) -> bool:
        return self._port.before_tick()

    def _publishing(self) -> frozenset[Publisher]:
        """The outputs to publish: those with subscribers, and in lockstep
        the answers the partners and a conductor await, whose first ticks
        must reach a subscription matched late (transient local)."""
        active = self.outputs.active
        return active | self._port.always if self.ticker.lockstep else active

    def advance(self, step: Step, t_ns: int) -> bool:
        """The geometry at the held swingarm angle, the mode's step, its
        outputs stamped with the simulation's time and wheel/wrench last.  A
        lockstep tick that stepped nothing (a held input the limits refuse)
        is still answered, with the torque held, or the graph would wait."""
        port, swingarm = self._port, self._swingarm
        if swingarm.pose is not None:
            swingarm.update()
        result = port.step(step, t_ns)
        active = self._publishing()
        wheel = port.wheel
        if result is not None:
            stamp_ns = self.ticker.time.time_ns
            stamp = Time()
            set_stamp(stamp, stamp_ns)
            port.publish(stamp, active)
            if swingarm.pose is not None:
                swingarm.publish(result, stamp, active)
            wheel.publish_wrench(active, stamp_ns, port.answer_torque())
        if self.ticker.lockstep and self.outputs.answered_ns(wheel.wrench) != t_ns:
            wheel.publish_wrench(active, t_ns, wheel.answer_torque)
        return result is not None

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """~/reset: the drive back to rest, the chain whole (a broken chain
        is repaired), energy totals zero; the parameters stay."""
        self._port.reset()
        response.success = True
        response.message = "chain drive reset: at rest, the chain whole, energy totals zero"
        self.get_logger().info(response.message)
        return response

    # -- diagnostics -------------------------------------------------------------

    def findings(self, now_ns: int) -> Findings:
        """The sprockets, the mode's findings, the swingarm's and the model
        result's envelope."""
        p = self._model.params
        found = Findings(
            [
                ("sprocket_set", p.sprocket_set),
                ("driving_teeth", str(p.driving_teeth)),
                ("driven_teeth", str(p.driven_teeth)),
                ("stale_input_action", self._config.stale_input_action),
            ]
        )
        result: ChainResult | None = self._port.result
        found += self._port.findings(now_ns) + self._swingarm.findings(result, p)
        if result is not None and result.extrapolated:
            found.warnings.append("outside the fitted envelope: " + "; ".join(result.notes))
        return found

    def hardware_id(self) -> str:
        p = self._model.params
        return p.sprocket_set or f"custom {p.driving_teeth}/{p.driven_teeth}"

    def report_done(self) -> None:
        self._port.report_done()


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    files = params_files(argv)
    return run(NODE_NAME, lambda: ChainDriveNode(params_files=files), help_text(), argv)


if __name__ == "__main__":
    sys.exit(main())
