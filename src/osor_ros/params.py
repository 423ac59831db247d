"""Declaring parameters with a description and a range, and reading them back typed.

Every parameter of every OSOR node goes through these helpers, so each one carries a descriptor
(``ros2 param describe`` shows it) and an out-of-range override fails at construction with the
parameter's name, value and range.
"""

from __future__ import annotations

from collections.abc import Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node


class ParameterError(ValueError):
    """A parameter value outside its declared range or of the wrong type."""


def declare_float(
    node: Node, name: str, default: float, description: str, *, low: float, high: float, read_only: bool = True
) -> float:
    descriptor = ParameterDescriptor(
        description=description,
        read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)],
    )
    value = _declare(node, name, float(default), descriptor)
    if isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, float) or not low <= value <= high:
        raise ParameterError(f"{node.get_name()}: parameter {name}={value!r} is outside [{low}, {high}]")
    return value


def declare_int(node: Node, name: str, default: int, description: str, *, low: int, high: int) -> int:
    descriptor = ParameterDescriptor(
        description=description,
        read_only=True,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)],
    )
    value = _declare(node, name, int(default), descriptor)
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ParameterError(f"{node.get_name()}: parameter {name}={value!r} is outside [{low}, {high}]")
    return value


def declare_string(node: Node, name: str, default: str, description: str) -> str:
    descriptor = ParameterDescriptor(description=description, read_only=True)
    value = _declare(node, name, default, descriptor)
    if not isinstance(value, str):
        raise ParameterError(f"{node.get_name()}: parameter {name}={value!r} must be a string")
    return value


def declare_bool(node: Node, name: str, default: bool, description: str) -> bool:
    descriptor = ParameterDescriptor(description=description, read_only=True)
    value = _declare(node, name, default, descriptor)
    if not isinstance(value, bool):
        raise ParameterError(f"{node.get_name()}: parameter {name}={value!r} must be true or false")
    return value


def declare_float_list(
    node: Node, name: str, default: list[float], description: str, *, length: int, low: float, high: float
) -> list[float]:
    """A list of ``length`` floats within [low, high]; changeable at run time (validate in a callback)."""
    descriptor = ParameterDescriptor(
        description=f"{description} ({length} values in [{low}, {high}])",
        floating_point_range=[FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)],
    )
    value = _declare(node, name, [float(v) for v in default], descriptor)
    problem = float_list_problem(value, length, low, high)
    if problem:
        raise ParameterError(f"{node.get_name()}: parameter {name}: {problem}")
    return [float(v) for v in value]


def float_list_problem(value: object, length: int, low: float, high: float) -> str:
    """Why ``value`` is not a list of ``length`` finite floats in [low, high]; empty if it is."""
    # Double arrays arrive as list (overrides) or array.array('d') (set_parameters calls).
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != length:
        return f"expected {length} values, got {value!r}"
    bad = [v for v in value if isinstance(v, bool) or not isinstance(v, (int, float)) or not low <= v <= high]
    return f"values {bad} are outside [{low}, {high}]" if bad else ""


def declare_string_list(node: Node, name: str, default: list[str], description: str) -> list[str]:
    descriptor = ParameterDescriptor(description=description, read_only=True)
    value = _declare(node, name, default, descriptor)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ParameterError(f"{node.get_name()}: parameter {name}={value!r} must be a list of strings")
    return value


def _declare(node: Node, name: str, default: object, descriptor: ParameterDescriptor) -> object:
    try:
        return node.declare_parameter(name, default, descriptor).value
    except Exception as error:  # rclpy raises several unrelated types for a bad override
        raise ParameterError(f"{node.get_name()}: parameter {name}: {error}") from None
