"""Declaring parameters with a description and a range, and reading them back typed.

Every parameter of every OSOR node goes through these helpers, so each one carries a descriptor
(``ros2 param describe`` shows it) and an out-of-range override fails at construction with the
parameter's name, value and range.
"""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node


class ParameterError(ValueError):
    """A parameter value outside its declared range or of the wrong type."""


def declare_float(node: Node, name: str, default: float, description: str, *, low: float, high: float) -> float:
    descriptor = ParameterDescriptor(
        description=description,
        read_only=True,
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
