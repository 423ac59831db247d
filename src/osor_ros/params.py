"""Declaring a node's parameters from its table of ``ParameterSpec`` and checking changes to them.

Every parameter carries a descriptor (``ros2 param describe`` shows its description and range); a
bad override fails at construction with the node, the parameter, the value and the range; a float
parameter takes an integer from ``ros2 param set`` too (a pre-set callback makes it a float before
rclpy's type check).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from osor_config import ConfigError
from osor_config.parameters import ParameterSpec, Value, check_value, read_node_parameters


class ParameterError(ValueError):
    """A parameter value outside its declared range or of the wrong type."""


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    described = f"{spec.description} ({spec.range_text()})" if spec.range_text() else spec.description
    result = ParameterDescriptor(description=described, read_only=spec.read_only)
    if spec.low is not None and spec.high is not None:
        if spec.kind is int:
            result.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
        elif spec.kind is float or spec.item_kind is float:
            result.floating_point_range = [
                FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)
            ]
    return result


def _ros_value(value: Value) -> object:
    return list(value) if isinstance(value, tuple) else value


def declare_parameters(node: Node, specs: Sequence[ParameterSpec]) -> dict[str, Value]:
    """Declare every parameter of ``specs`` on ``node`` and return their values, checked."""
    values: dict[str, Value] = {}
    where = node.get_fully_qualified_name()
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, _ros_value(spec.default), descriptor(spec)).value
            values[spec.name] = check_value(spec, value, where)
        except ConfigError as error:
            raise ParameterError(str(error)) from None
        except Exception as error:  # rclpy raises several unrelated types for a bad override
            raise ParameterError(f"{where}: parameter {spec.name}: {error}") from None
    node.add_pre_set_parameters_callback(_floats_from_integers({s.name: s for s in specs}))
    return values


def _floats_from_integers(specs: dict[str, ParameterSpec]):
    def convert(parameters: list[Parameter]) -> list[Parameter]:
        return [_as_float(parameter, specs.get(parameter.name)) for parameter in parameters]

    return convert


def _as_float(parameter: Parameter, spec: ParameterSpec | None) -> Parameter:
    if spec is not None and parameter.type_ == Parameter.Type.INTEGER and spec.kind is float:
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
    if spec is not None and parameter.type_ == Parameter.Type.INTEGER_ARRAY and spec.item_kind is float:
        return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in parameter.value])
    return parameter


def checked_changes(node: Node, specs: Sequence[ParameterSpec], parameters: list[Parameter]) -> dict[str, Value]:
    """The values of a set-parameters request, checked; raises ConfigError naming the bad one."""
    by_name = {spec.name: spec for spec in specs}
    where = node.get_fully_qualified_name()
    return {p.name: check_value(by_name[p.name], p.value, where) for p in parameters if p.name in by_name}


def overrides(values: dict[str, Value]) -> list[Parameter]:
    """``parameter_overrides`` for a node from checked values."""
    return [Parameter(name, value=_ros_value(value)) for name, value in values.items()]


def parameter_files(args: Sequence[str] | None) -> list[Path]:
    """The ``--params-file`` paths among the ROS arguments of ``args`` (``--ros-args ... [--]``)."""
    files, in_ros_args, tokens = [], False, list(args or [])
    for index, token in enumerate(tokens):
        if token == "--ros-args":
            in_ros_args = True
        elif token == "--":
            in_ros_args = False
        elif in_ros_args and token == "--params-file" and index + 1 < len(tokens):
            files.append(Path(tokens[index + 1]))
    return files


def file_overrides(args: Sequence[str] | None, node_name: str, specs: Sequence[ParameterSpec]) -> list[Parameter]:
    """A node's section of every ``--params-file`` in ``args``, checked and typed, as overrides: so a
    node started on its own reads its files as ``osor up`` does (integers for floats accepted,
    unknown names refused) instead of as rcl would."""
    values: dict[str, Value] = {}
    for path in parameter_files(args):
        values.update(read_node_parameters(path, {node_name: specs}, only=node_name).get(node_name, {}))
    return overrides(values)
