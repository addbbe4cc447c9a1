"""ROS 2 parameters of the node: the model's specs plus the node's own, and
their defaults (their descriptors are chain_drive.descriptors')."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from ament_index_python.packages import get_package_share_directory
from chain_model_py.specs import DEFAULT_VALUES, PARAMETER_SPECS, ParameterError, ParamSpec
from chain_model_py.steps import check_step_lengths

from .cdr import AXES
from .descriptors import PARAMETER_TYPES, RCLPY_PARAMETERS, descriptor, to_ros_value
from .timing import TIMING_SPECS

__all__ = [
    "ALL_SPECS",
    "DEFAULTS",
    "NODE_NAME",
    "NODE_SPECS",
    "PARAMETER_TYPES",
    "RCLPY_PARAMETERS",
    "NodeConfig",
    "default_params_file",
    "descriptor",
    "to_ros_value",
]

NODE_NAME = "chain_drive"

NODE_SPECS: dict[str, ParamSpec] = {
    **TIMING_SPECS,
    **{
        s.name: s
        for s in (
            ParamSpec(
                "input_timeout",
                "float",
                0.5,
                "An input older than this is stale: diagnostics warn and stale_input_action applies.",
                "s",
                0.001,
                3600.0,
            ),
            ParamSpec(
                "stale_input_action",
                "str",
                "hold",
                "'hold': keep stepping with the last samples; 'fade': ramp the engine torque to zero over "
                "stale_fade_time once the inputs are stale.",
                choices=("hold", "fade"),
            ),
            ParamSpec(
                "stale_fade_time", "float", 0.5, "Time to ramp the torque to zero when fading.", "s", 0.001, 60.0
            ),
            ParamSpec(
                "axis",
                "str",
                "z",
                "Axis of engine/twist angular velocity, engine/wrench torque and the stamped outputs "
                "(on a command line quote y, which YAML reads as true: -p \"axis:='y'\").",
                choices=AXES,
            ),
            ParamSpec("engine_joint", "str", "", "Joint read from engine/joint_state; empty takes the first joint."),
            ParamSpec(
                "hub_joint",
                "str",
                "",
                "Joint whose velocity is read from hub/joint_state (coupled mode); empty takes the first joint.",
            ),
            ParamSpec("wheel_joint", "str", "wheel_sprocket", "Joint name published on wheel/joint_state."),
            ParamSpec("wheel_frame_id", "str", "wheel_sprocket", "frame_id of wheel/wrench and wheel/twist."),
            ParamSpec("engine_frame_id", "str", "engine_sprocket", "frame_id of engine/load_wrench (coupled mode)."),
            ParamSpec(
                "swingarm_joint",
                "str",
                "",
                "Joint whose position (the swingarm angle, rad) is read from swingarm/joint_state (swingarm.enabled); "
                "empty takes the first joint.",
            ),
            ParamSpec(
                "swingarm_frame_id",
                "str",
                "swingarm_pivot",
                "frame_id of chain/axle_wrench (swingarm.enabled): a frame at the swingarm pivot, fixed to the "
                "motorcycle's frame, x forward and z up; the wrench's torque is taken about its origin.",
            ),
            ParamSpec(
                "qos_profile",
                "str",
                "reliable",
                "QoS of the data topics: 'reliable' (reliable, keep last qos_depth) or 'sensor_data' (best effort, "
                "keep last 5).",
                choices=("reliable", "sensor_data"),
                read_only=True,
            ),
            ParamSpec(
                "qos_depth",
                "int",
                10,
                "History depth of the reliable QoS; the engine inputs keep at most 10, since only their newest "
                "samples matter.",
                "messages",
                1,
                10000,
                read_only=True,
            ),
        )
    },
}

ALL_SPECS: dict[str, ParamSpec] = {**PARAMETER_SPECS, **NODE_SPECS}


@dataclass(frozen=True)
class NodeConfig:
    """The node's own parameters, validated."""

    rate_hz: float
    max_step: float
    lockstep: bool
    input_timeout: float
    stale_input_action: str
    stale_fade_time: float
    axis: str
    engine_joint: str
    hub_joint: str
    wheel_joint: str
    wheel_frame_id: str
    engine_frame_id: str
    swingarm_joint: str
    swingarm_frame_id: str
    qos_profile: str
    qos_depth: int

    @classmethod
    def from_values(cls, values: dict[str, Any]) -> NodeConfig:
        """Raises ParameterError naming the parameter."""
        config = cls(**{name: spec.check(values[name]) for name, spec in NODE_SPECS.items()})  # type: ignore[arg-type]
        check_step_lengths(values)
        if config.lockstep and config.qos_profile != "reliable":
            raise ParameterError("lockstep", "needs qos_profile 'reliable': a best-effort output could lose a tick")
        return config


def default_params_file() -> str:
    """params/chain_drive.yaml as installed in the package's share folder."""
    return os.path.join(get_package_share_directory("chain_drive"), "params", "chain_drive.yaml")


DEFAULTS: dict[str, Any] = {**DEFAULT_VALUES, **{name: spec.default for name, spec in NODE_SPECS.items()}}
"""Every parameter's default, from the spec tables: the installed
params/chain_drive.yaml holds the same values (it is written from them)."""
