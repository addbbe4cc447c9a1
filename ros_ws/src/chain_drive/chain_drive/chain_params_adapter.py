"""The chain node's parameters as ROS 2 parameters: declared with their
descriptors, the start-up values resolved (a sprocket set implies its
teeth), every change validated as a whole with the model it will run, and
the errors naming where a bad value came from.  The one place where the
parameters are looked up by name."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

from chain_model_py.messages import brief
from chain_model_py.paramfile import read_parameter_file
from chain_model_py.specs import PARAMETER_SPECS
from chain_model_py.sprockets import SET_KEYS, resolved_values
from chain_model_py.swingarm import SwingarmPose
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.parameter import Parameter

from chain_model_py import ChainModel, ChainParams, ParameterError, ParameterFileError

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
from .runtime import StartupError

PoseFor = Callable[[ChainParams], SwingarmPose | None]
"""The swingarm geometry a parameter set gives at the current angle; raises ValueError."""


class Pending(NamedTuple):
    """A change validated, to apply between ticks: it cannot fail there."""

    values: dict[str, Any]
    config: NodeConfig
    model: ChainModel
    pose: SwingarmPose | None


def changes(parameters: Sequence[Parameter]) -> dict[str, Any]:
    """A parameter change as values by name, the node's own parameters only
    (rclpy's, such as use_sim_time, are rclpy's business)."""
    return {p.name: plain_list(p.value) for p in parameters if p.name in ALL_SPECS}


def validated(values: dict[str, Any]) -> tuple[ChainParams, NodeConfig]:
    """The model's parameters and the node's own from ``values``; raises
    ParameterError naming the parameter."""
    core = {name: values[name] for name in PARAMETER_SPECS}
    params = ChainParams.from_values(core, source="parameters", base_dir=share_params_dir())
    return params, NodeConfig.from_values(values)


def share_params_dir() -> str:
    return os.path.dirname(default_params_file())


def set_label(p: ChainParams) -> str:
    """The sprockets' origin as the logs say it."""
    return f"set {p.sprocket_set}" if p.sprocket_set else "custom"


class ChainParameters:
    """The node's parameter values, the change waiting to be applied and the
    names changed since they were last logged."""

    def __init__(self, node: TypedNode, params_files: Sequence[str]) -> None:
        self._node = node
        self._params_files = tuple(params_files)
        self.values: dict[str, Any] = {}
        self.pending: Pending | None = None
        self._unlogged: set[str] = set()

    def declare(self) -> tuple[ChainModel, NodeConfig]:
        """Declare every parameter with its descriptor and default, resolve
        the start-up values (resolved_values' rule) and show the teeth a set
        resolved to.  Raises StartupError naming where a bad value came from."""
        node = self._node
        overridden = set(node.startup_overrides())
        node.warn_unknown_overrides({*ALL_SPECS, *RCLPY_PARAMETERS})
        for name, spec in ALL_SPECS.items():
            try:
                node.declare_typed(name, to_ros_value(spec, DEFAULTS[name]), descriptor(spec), spec.kind)
            except ParameterTypeError as exc:
                raise StartupError(f"{self.origin(name)}: {exc}") from None
            except (InvalidParameterTypeException, InvalidParameterValueException, ParameterException) as exc:
                raise StartupError(f"{self.origin(name)}: parameter '{name}': {exc}") from None
        declared = {name: plain_list(node.get_parameter(name).value) for name in ALL_SPECS}
        try:
            values = resolved_values(DEFAULTS, {k: declared[k] for k in overridden if k in ALL_SPECS})
            params, config = validated(values)
            model = ChainModel(params)
        except ParameterError as exc:
            raise StartupError(f"{self.origin(exc.key)}: {exc.key}: {exc.message}") from None
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        resolved = [Parameter(k, value=values[k]) for k in ("sprocket_set", *SET_KEYS) if values[k] != declared[k]]
        if resolved:
            node.set_parameters(resolved)
        self.values = values
        return model, config

    def origin(self, key: str) -> str:
        """Where the start-up value of ``key`` came from: the last parameter
        file that sets it for this node (rcl lets files win over -p), the
        command line, or the built-in defaults."""
        node = self._node
        for path in reversed(self._params_files):
            try:
                if key in read_parameter_file(path, node.get_name(), node.get_namespace()):
                    return path
            except ParameterFileError:
                continue
        return "command line" if key in node.startup_overrides() else "the built-in defaults"

    def pre_set(self, parameters: list[Parameter]) -> list[Parameter]:
        """Add the sprocket parameters a change implies (resolved_values'
        rule), so that rclpy stores what the model will run.  Any value a
        client can send passes through untouched when it cannot be resolved:
        rclpy's type check or :meth:`check` then rejects it with the reason."""
        try:
            resolved = resolved_values(self.values, changes(parameters))
        except (ParameterError, TypeError, ValueError):
            return parameters
        named = {p.name for p in parameters}
        implied = [
            Parameter(k, value=resolved[k])
            for k in ("sprocket_set", *SET_KEYS)
            if k not in named and resolved[k] != self.values[k]
        ]
        return [*parameters, *implied]

    def check(self, parameters: list[Parameter], pose_for: PoseFor) -> SetParametersResult:
        """Validate the change as a whole; build the new model now, so that
        applying it between ticks cannot fail."""
        self.pending = None
        for p in parameters:
            if p.name not in ALL_SPECS and p.name not in RCLPY_PARAMETERS:
                return SetParametersResult(successful=False, reason=f"{brief(p.name)}: not a parameter of {NODE_NAME}")
        try:
            values = resolved_values(self.values, changes(parameters))
            params, config = validated(values)
            model = ChainModel(params)
        except (ParameterError, TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        try:
            pose = pose_for(params)
        except ValueError as exc:  # the held angle's: swingarm.angle was checked with the parameters
            return SetParametersResult(successful=False, reason=f"swingarm: at the current swingarm angle: {exc}")
        self.pending = Pending(values, config, model, pose)
        return SetParametersResult(successful=True)

    def take_pending(self) -> Pending | None:
        """The change rclpy stored, now the node's values (None: none waits)."""
        pending, self.pending = self.pending, None
        if pending is not None:
            self._unlogged.update(k for k, v in pending.values.items() if v != self.values[k])
            self.values = pending.values
        return pending

    def log_changes(self, logger: RcutilsLogger, p: ChainParams) -> None:
        """The changes accepted since the last call in one line: ``ros2 param
        load`` sets a file's parameters one by one."""
        if not self._unlogged:
            return
        names = sorted(self._unlogged)
        self._unlogged.clear()
        shown = ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")
        logger.info(f"parameters changed: {shown}; now {p.driving_teeth}/{p.driven_teeth} sprockets ({set_label(p)})")
