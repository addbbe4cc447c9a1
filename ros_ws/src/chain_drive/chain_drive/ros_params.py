"""ROS 2 parameters of the node: the model's specs plus the node's own, as
descriptors with units and ranges, and the installed defaults."""

from __future__ import annotations

import os
from typing import Any

from ament_index_python.packages import get_package_share_directory
from chain_model_py.parameters import PARAMETER_SPECS, ParamSpec
from chain_model_py.paramfile import read_parameter_file
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

NODE_NAME = "chain_drive"

NODE_SPECS: dict[str, ParamSpec] = {
    s.name: s
    for s in (
        ParamSpec("rate_hz", "float", 1000.0, "Rate of the simulation timer.", "Hz", 1.0, 10000.0, read_only=True),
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
        ParamSpec("stale_fade_time", "float", 0.5, "Time to ramp the torque to zero when fading.", "s", 0.001, 60.0),
        ParamSpec(
            "axis",
            "str",
            "z",
            "Axis of engine/twist angular velocity, engine/wrench torque and the stamped outputs "
            "(on a command line quote y, which YAML reads as true: -p \"axis:='y'\").",
            choices=("x", "y", "z"),
        ),
        ParamSpec("engine_joint", "str", "", "Joint read from engine/joint_state; empty takes the first joint."),
        ParamSpec("wheel_joint", "str", "wheel_sprocket", "Joint name published on wheel/joint_state."),
        ParamSpec("wheel_frame_id", "str", "wheel_sprocket", "frame_id of wheel/wrench and wheel/twist."),
        ParamSpec(
            "qos_profile",
            "str",
            "reliable",
            "QoS of the data topics: 'reliable' (reliable, keep last qos_depth) or 'sensor_data' (best effort, "
            "keep last 5).",
            choices=("reliable", "sensor_data"),
            read_only=True,
        ),
        ParamSpec("qos_depth", "int", 10, "History depth of the reliable QoS.", "messages", 1, 10000, read_only=True),
    )
}

ALL_SPECS: dict[str, ParamSpec] = {**PARAMETER_SPECS, **NODE_SPECS}

_TYPES = {
    "bool": ParameterType.PARAMETER_BOOL,
    "int": ParameterType.PARAMETER_INTEGER,
    "float": ParameterType.PARAMETER_DOUBLE,
    "str": ParameterType.PARAMETER_STRING,
    "str[]": ParameterType.PARAMETER_STRING_ARRAY,
    "int[]": ParameterType.PARAMETER_INTEGER_ARRAY,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The parameter descriptor `ros2 param describe` shows for a spec."""
    d = ParameterDescriptor(
        name=spec.name,
        type=_TYPES[spec.kind],
        description=spec.describe(),
        additional_constraints=f"unit: {spec.unit}" if spec.unit else "",
        read_only=spec.read_only,
    )
    if spec.low is not None and spec.high is not None:
        if spec.kind == "float":
            d.floating_point_range = [FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)]
        elif spec.kind == "int":
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return d


def default_params_file() -> str:
    """params/chain_drive.yaml as installed in the package's share folder."""
    return os.path.join(get_package_share_directory("chain_drive"), "params", "chain_drive.yaml")


def installed_defaults() -> dict[str, Any]:
    """Every parameter's default: the spec's, overridden by the installed
    parameter file, which thereby applies when the node starts with no
    arguments while --params-file and -p still override it."""
    defaults: dict[str, Any] = {name: spec.default for name, spec in ALL_SPECS.items()}
    defaults.update(read_parameter_file(default_params_file(), NODE_NAME))
    return defaults


def to_ros_value(spec: ParamSpec, value: Any) -> Any:
    """A value in the type rclpy declares for the spec (lists for arrays)."""
    return list(value) if spec.kind.endswith("[]") else value
