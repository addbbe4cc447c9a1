"""The parameter types of every node of the workspace (chain_drive_node,
engine_sim, vehicle_sim), one rule for all: an integer is taken wherever a
double is declared and stored as a double, on ``-p``, in a parameter file,
over the parameter services (``ros2 param set`` and ``ros2 param load`` send
an integer for ``2000``) and from launch arguments (launch_ros reads them as
YAML); any other wrong type is refused in one line that says the fix.  And
the overridden names no node declares, warned about with a did-you-mean."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from chain_model_py.paramfile import unknown_parameter_warning
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

_KINDS = {
    "bool": "true or false",
    "int": "an integer",
    "float": "a number",
    "str": "a string",
    "bool[]": "a list of true/false",
    "int[]": "a list of integers",
    "float[]": "a list of numbers",
    "str[]": "a list of strings",
}

PARAMETER_TYPES = {
    "bool": Parameter.Type.BOOL,
    "int": Parameter.Type.INTEGER,
    "float": Parameter.Type.DOUBLE,
    "str": Parameter.Type.STRING,
    "bool[]": Parameter.Type.BOOL_ARRAY,
    "int[]": Parameter.Type.INTEGER_ARRAY,
    "float[]": Parameter.Type.DOUBLE_ARRAY,
    "str[]": Parameter.Type.STRING_ARRAY,
}
"""The rclpy type of each kind: given, not guessed from the value, which
takes an empty list for a byte array."""


class ParameterTypeError(ValueError):
    """A value of the wrong type for its parameter: the message is one line
    that names the parameter and says what to write."""


def kind_of(default: Any) -> str:
    """The kind (a key of _KINDS) of a parameter whose default is ``default``;
    a list takes its first element's, a list of numbers being of floats."""
    if isinstance(default, list | tuple):
        return f"{kind_of(default[0])}[]" if default else "float[]"
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    return "float" if isinstance(default, float) else "str"


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _scalar(kind: str, value: Any) -> Any:
    """``value`` as ``kind``, or None when it is not of that kind."""
    if kind == "float":
        return float(value) if _is_int(value) or isinstance(value, float) else None
    if kind == "int":
        return value if _is_int(value) else None
    if kind == "bool":
        return value if isinstance(value, bool) else None
    return value if isinstance(value, str) else None


def _written(kind: str, value: Any) -> str:
    """``value`` as a parameter file or -p writes a ``kind``."""
    if kind == "bool":
        return "true" if value else "false"
    if kind == "str":
        return f"'{value}'"
    return repr(value)


def _fix(kind: str, value: Any, default: Any) -> str:
    """What to write instead of ``value``: the value itself in the right
    type where it has one (17 for 17.0, 2000.0 for '2000'; the two whole
    numbers beside 17.5), else the default."""
    if kind == "int" and isinstance(value, float) and math.isfinite(value):
        if value.is_integer():
            return str(int(value))
        return f"a whole number, {math.floor(value)} or {math.ceil(value)}"
    if kind == "float" and isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if math.isfinite(number):  # a bare nan or 1e400 is no number to YAML or the range
            return f"{number!r}, without quotes"
    if kind == "str" and isinstance(value, bool | int | float):
        return "it in quotes (YAML reads y, yes, on and true as true, and numbers as numbers)"
    return f"a value such as {_written(kind, default)}"


def typed_value(name: str, kind: str, value: Any, default: Any) -> Any:
    """``value`` in the type a ``kind`` parameter is declared with (an integer
    as a double where a double is declared, arrays as lists).  Raises
    ParameterTypeError with the fix otherwise."""
    if kind.endswith("[]"):
        element = kind[:-2]
        items = [_scalar(element, v) for v in value] if isinstance(value, list | tuple) else None
        if items is None or any(i is None for i in items):
            example = ", ".join(_written(element, v) for v in default) if default else ""
            raise ParameterTypeError(f"{name} is {_KINDS[kind]}: write [{example}]")
        return items
    typed = _scalar(kind, value)
    if typed is None:
        raise ParameterTypeError(f"{name} is {_KINDS[kind]}: write {_fix(kind, value, default)}")
    return typed


def plain_list(value: Any) -> Any:
    """rclpy's arrays (array.array) and tuples as lists; scalars and strings as they are."""
    return value if isinstance(value, str | bytes) or not isinstance(value, Iterable) else list(value)


class TypedNode(Node):
    """A node whose parameters follow this module's rule: declared with
    :meth:`declare_typed`, set through :meth:`set_parameters_atomically`
    (which both parameter services call) and :meth:`set_parameters` (the
    node's own calls)."""

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        self._parameter_kinds: dict[str, tuple[str, Any]] = {}
        """Kind and default of every parameter declared with declare_typed."""
        super().__init__(node_name, **kwargs)

    def startup_overrides(self) -> dict[str, Any]:
        """The values --params-file and -p gave this node, by name.  rclpy
        keeps them only in a private attribute; this is the one place that
        reads it."""
        return {name: p.value for name, p in self._parameter_overrides.items()}

    def warn_unknown_overrides(self, known: Iterable[str]) -> None:
        """One warning per overridden name that is not a parameter of this node."""
        names = set(known)
        for name in sorted(set(self.startup_overrides()) - names):
            self.get_logger().warning(unknown_parameter_warning(name, names))

    def declare_typed(self, name: str, default: Any, descriptor: ParameterDescriptor, kind: str) -> Any:
        """Declare ``name`` with the start-up override in the declared type, or
        ``default``; the value declared.  Raises ParameterTypeError for an
        override of the wrong type, and rclpy's exceptions for one out of range."""
        self._parameter_kinds[name] = (kind, default)
        overrides = self.startup_overrides()
        value = typed_value(name, kind, plain_list(overrides[name]), default) if name in overrides else default
        return self.declare_parameter(name, value, descriptor, ignore_override=True).value

    def _typed(self, parameters: Sequence[Parameter]) -> list[Parameter]:
        """``parameters`` in their declared types; others untouched (rclpy's
        own, undeclared names and unset values are rclpy's business)."""
        kinds = self._parameter_kinds

        def typed(p: Parameter) -> Parameter:
            if p.name not in kinds or p.type_ == Parameter.Type.NOT_SET:
                return p
            kind, default = kinds[p.name]
            return Parameter(p.name, PARAMETER_TYPES[kind], typed_value(p.name, kind, plain_list(p.value), default))

        return [typed(p) for p in parameters]

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        try:
            typed = self._typed(parameter_list)
        except ParameterTypeError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return super().set_parameters_atomically(typed)

    def set_parameters(self, parameter_list: list[Parameter]) -> list[SetParametersResult]:
        # As rclpy's: one at a time, in order.
        return [self.set_parameters_atomically([p]) for p in parameter_list]
