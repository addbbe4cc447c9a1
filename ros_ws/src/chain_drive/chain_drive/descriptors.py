"""Parameter specs as ROS 2 parameters, for every node of the workspace: the
descriptor ``ros2 param describe`` shows (type, unit, range, description),
the value in the type rclpy declares, and rclpy's own parameters."""

from __future__ import annotations

from typing import Any

from chain_model_py.specs import ParamSpec
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from . import node_params

RCLPY_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})
"""Parameters every rclpy node declares itself: ``ros2 param dump`` writes
them, so a dump passed back with --params-file or ``ros2 param load`` must
find them known.  rclpy's own descriptors and callbacks govern them."""

PARAMETER_TYPES = {kind: rclpy_type.value for kind, rclpy_type in node_params.PARAMETER_TYPES.items()}
"""Each kind's ParameterType, as a descriptor names it."""


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The parameter descriptor `ros2 param describe` shows for a spec."""
    d = ParameterDescriptor(
        name=spec.name,
        type=PARAMETER_TYPES[spec.kind],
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


def to_ros_value(spec: ParamSpec, value: Any) -> Any:
    """A value in the type rclpy declares for the spec (lists for arrays)."""
    return list(value) if spec.kind.endswith("[]") else value
