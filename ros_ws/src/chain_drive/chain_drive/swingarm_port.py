"""The swingarm side of the node (swingarm.enabled, switchable at runtime):
the swingarm angle in, the chain's loads on the rear axle, the centre
distance and the clearance out (chain_model_py.swingarm, .clearance)."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from chain_model_py.clearance import pose_verdict
from chain_model_py.model import ChainResult
from chain_model_py.swingarm import SwingarmLayout, SwingarmPose, swingarm_angle_error, swingarm_pose
from geometry_msgs.msg import WrenchStamped
from rclpy.publisher import Publisher
from std_msgs.msg import Float64

from chain_model_py import ChainParams

from .diagnostics import Findings
from .drive_port import DrivePort
from .held import HeldInput
from .ros_params import NodeConfig
from .sim import SimulationNode

ANGLE_TOPICS = ("swingarm/angle", "swingarm/joint_state")


class SwingarmPort:
    """The geometry at the held swingarm angle (swingarm/angle, or
    swingarm/joint_state's position), or at swingarm.angle until one comes;
    in coupled mode the drive's lash follows it."""

    def __init__(self, node: SimulationNode, drive: DrivePort, config: NodeConfig) -> None:
        self._node = node
        self._drive = drive
        self._config = config
        self.pose: SwingarmPose | None = None
        """The geometry at the current swingarm angle; None while swingarm.enabled is false."""
        self._layout: SwingarmLayout | None = None
        self._angle: HeldInput | None = None
        self._outputs: tuple[Publisher, ...] = ()
        self.configure(config)

    def configure(self, config: NodeConfig) -> None:
        self._config = config
        self._m_axle_wrench = WrenchStamped()
        self._m_axle_wrench.header.frame_id = config.swingarm_frame_id

    def _angle_error(self, value: float) -> str | None:
        """An angle is checked against the layout (finite, within +/- pi/2,
        sprockets apart) in a microsecond; the geometry follows once per
        tick (:meth:`update`)."""
        layout = self._layout
        return None if layout is None else swingarm_angle_error(layout, value)

    def pose_for(self, params: ChainParams) -> SwingarmPose | None:
        """The geometry for ``params`` at the current angle: the held input's
        while swingarm.enabled stays true, else swingarm.angle; None when
        disabled.  Raises ValueError when the sprockets would overlap there."""
        if not params.swingarm.enabled:
            return None
        held = self._angle
        angle = held.value if held is not None and held.received and self.pose is not None else params.swingarm.angle
        return swingarm_pose(params.swingarm_layout(), angle)

    def apply(self, params: ChainParams, pose: SwingarmPose | None) -> None:
        """Switch the swingarm's topics on or off with swingarm.enabled, and
        take the new geometry (and in coupled mode its lash)."""
        node = self._node
        if pose is not None and self._angle is None:
            self._angle = node.inputs.float_input(ANGLE_TOPICS[0], 0.0, self._angle_error, polled=True)
            node.inputs.joint_input(ANGLE_TOPICS[1], self._swingarm_joint, {"position": self._angle})
            self._axle_wrench = node.outputs.add(WrenchStamped, "chain/axle_wrench")
            self._center = node.outputs.add(Float64, "chain/center_distance")
            self._clearance = node.outputs.add(Float64, "chain/clearance")
            self._outputs = (self._axle_wrench, self._center, self._clearance)
        elif pose is None and self._angle is not None:
            for topic in ANGLE_TOPICS:
                node.inputs.remove(topic)
            for publisher in self._outputs:
                node.outputs.remove(publisher)
            self._angle, self._outputs = None, ()
        self._layout = None if pose is None else params.swingarm_layout()
        self._set_pose(pose)

    def _swingarm_joint(self) -> str:
        return self._config.swingarm_joint

    def _set_pose(self, pose: SwingarmPose | None) -> None:
        self.pose = pose
        # The lash follows the geometry: the chain's extra length at this angle.
        self._drive.set_lash(None if pose is None else max(pose.extra_length_m, 0.0))

    def update(self) -> None:
        """The geometry anew when the held angle moved: once per tick at most
        (swingarm_pose, about 50 us); the loads are taken per tick from its
        span directions (SwingarmPose.loads_for, under a microsecond)."""
        pose, held = self.pose, self._angle
        if pose is None or held is None or not held.received or held.value == pose.swingarm_angle_rad:
            return
        if self._layout is None:
            return
        try:
            self._set_pose(swingarm_pose(self._layout, held.value))
        except ValueError as exc:  # checked when it arrived, so not expected
            self._node.reject("held input", str(exc))
            held.value = pose.swingarm_angle_rad

    def publish(self, r: ChainResult, stamp: Time, active: frozenset[Publisher]) -> None:
        """chain/axle_wrench: the span forces' resultant on the rear axle
        (force.x, force.z) and their moment about the pivot on their own
        lines (torque.y), which is where the frame's origin is, so that the
        wrench is the chain's pull on swingarm and wheel together (the
        chain's part of anti-squat); chain/center_distance, chain/clearance."""
        pose = self.pose
        if not active or pose is None:
            return
        if self._axle_wrench in active:
            fx, fz, moment, _ = pose.loads_for(r)
            w = self._m_axle_wrench
            w.header.stamp = stamp
            w.wrench.force.x = fx
            w.wrench.force.z = fz
            w.wrench.torque.y = moment
            self._axle_wrench.publish(w)
        m = self._drive.wheel.m
        for publisher, value in ((self._center, pose.center_distance_m), (self._clearance, pose.clearance_m)):
            if publisher in active:
                m.data = value
                publisher.publish(m)

    def findings(self, result: ChainResult | None, params: ChainParams) -> Findings:
        """The pose's values and its verdict (chain_model_py.clearance); none while disabled."""
        pose = self.pose
        if pose is None:
            return Findings()
        held = self._angle
        source = held.source if held is not None and held.received else ""
        kv = [
            ("swingarm_angle_rad", f"{pose.swingarm_angle_rad:.6g}"),
            ("swingarm_angle_source", source or "swingarm.angle"),
            ("center_distance_m", f"{pose.center_distance_m:.6g}"),
            ("extra_length_m", f"{pose.extra_length_m:.6g}"),
            ("clearance_m", f"{pose.clearance_m:.6g}"),
        ]
        if result is not None:
            fx, fz, moment, axle_moment = pose.loads_for(result)
            kv += [
                ("axle_force_x_N", f"{fx:.6g}"),
                ("axle_force_z_N", f"{fz:.6g}"),
                ("moment_about_pivot_Nm", f"{moment:.6g}"),
                ("axle_force_moment_about_pivot_Nm", f"{axle_moment:.6g}"),
            ]
        lash = self._drive.lash_m
        if lash is not None:
            kv.append(("lash_m", f"{lash:.6g}"))
        found = Findings(kv)
        verdict = pose_verdict(pose, params.swingarm)
        if verdict is not None:
            (found.errors if verdict.level == "error" else found.warnings).append(verdict.message)
        return found
