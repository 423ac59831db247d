"""Node parameters as data: each node's parameters are a table of :class:`ParameterSpec`, and values
(from a ros__parameters file, an override or ``ros2 param set``) are checked against it here,
without ROS, so a whole configuration can be validated before anything starts.

A float parameter accepts an integer (``slew_kpa_per_s: 1000``, ``ros2 param set ... 5``), as
anyone writing YAML or a shell command expects. An unknown name is an error naming the closest
valid one.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .loader import ConfigError, read_config

Value = bool | int | float | str | tuple[float, ...] | tuple[str, ...]


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: its default (which sets its type), description, range and whether it may
    change at run time. Lists have a fixed ``length`` if given; numbers a closed range."""

    name: str
    default: Value
    description: str
    low: float | None = None
    high: float | None = None
    length: int | None = None
    read_only: bool = True

    @property
    def kind(self) -> type:
        """bool, int, float, str, or tuple (a list of floats or of strings: see ``item_kind``)."""
        return type(self.default)

    @property
    def item_kind(self) -> type | None:
        if not isinstance(self.default, tuple):
            return None
        return str if self.default and isinstance(self.default[0], str) else float

    def range_text(self) -> str:
        parts = []
        if self.low is not None or self.high is not None:
            parts.append(f"[{self.low}, {self.high}]")
        if self.length is not None:
            parts.append(f"{self.length} values")
        return ", ".join(parts)


def closest(name: str, valid: Sequence[str]) -> str:
    """'; did you mean X?' for the closest of ``valid``, or the valid names if none is close."""
    match = difflib.get_close_matches(name, valid, n=1, cutoff=0.6)
    return f"did you mean {match[0]!r}?" if match else f"valid: {', '.join(valid)}"


def name_indices(names: str, valid: Sequence[str], parameter: str, what: str) -> tuple[int, ...]:
    """The indices in ``valid`` of a comma-separated list of names, sorted (empty: none); a
    ConfigError naming ``parameter`` and the closest valid name for an unknown ``what``."""
    indices = set()
    for name in (part.strip() for part in names.split(",") if part.strip()):
        if name not in valid:
            raise ConfigError(f"{parameter}: unknown {what} {name!r}; {closest(name, valid)}")
        indices.add(valid.index(name))
    return tuple(sorted(indices))


def check_value(spec: ParameterSpec, value: object, where: str) -> Value:
    """``value`` for ``spec``, typed as the spec's default (an int becomes a float where a float is
    expected); ConfigError naming ``where`` otherwise."""

    def fail(problem: str) -> ConfigError:
        return ConfigError(f"{where}: {spec.name}: {problem}")

    if spec.kind is tuple:
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise fail(f"expected a list, got {value!r}")
        if spec.length is not None and len(value) != spec.length:
            raise fail(f"expected {spec.length} values, got {len(value)}")
        if spec.item_kind is str:
            if not all(isinstance(item, str) for item in value):
                raise fail(f"expected a list of strings, got {value!r}")
            return tuple(value)
        return tuple(_number(spec, item, fail) for item in value)
    if spec.kind is bool:
        if not isinstance(value, bool):
            raise fail(f"expected true or false, got {value!r}")
        return value
    if spec.kind is str:
        if not isinstance(value, str):
            raise fail(f"expected a string, got {value!r}")
        return value
    if spec.kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise fail(f"expected an integer, got {value!r}")
        return int(_in_range(spec, value, fail))
    return _number(spec, value, fail)


def _number(spec: ParameterSpec, value: object, fail) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise fail(f"expected a finite number, got {value!r}")
    return float(_in_range(spec, value, fail))


def _in_range(spec: ParameterSpec, value: float, fail) -> float:
    if (spec.low is not None and value < spec.low) or (spec.high is not None and value > spec.high):
        raise fail(f"{value} is outside [{spec.low}, {spec.high}]")
    return value


def flatten(values: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    """Nested mappings as dotted names (``estimator: {gate_sigma: 5}`` -> ``estimator.gate_sigma``),
    as ROS flattens a parameter file."""
    flat: dict[str, object] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def check_parameters(specs: Sequence[ParameterSpec], values: Mapping[str, object], where: str) -> dict[str, Value]:
    """Every value of ``values`` (nested or dotted names) checked against ``specs``; an unknown name
    is a ConfigError naming the closest valid one."""
    by_name = {spec.name: spec for spec in specs}
    checked: dict[str, Value] = {}
    for name, value in flatten(values).items():
        spec = by_name.get(name)
        if spec is None:
            raise ConfigError(f"{where}: unknown parameter {name!r}; {closest(name, list(by_name))}")
        checked[name] = check_value(spec, value, where)
    return checked


def with_defaults(specs: Sequence[ParameterSpec], values: Mapping[str, Value]) -> dict[str, Value]:
    """Every parameter's value: ``values`` where given, the default elsewhere."""
    return {spec.name: values.get(spec.name, spec.default) for spec in specs}


def read_node_parameters(
    path: Path, nodes: Mapping[str, Sequence[ParameterSpec]], *, only: str | None = None
) -> dict[str, dict[str, Value]]:
    """The parameters of a ros__parameters file, by node name (a section may also be named by the
    node's full name, ``/osor/driver``), every one checked against ``nodes``. An unknown section or
    parameter is a ConfigError naming the closest valid one. With ``only``, the other sections are
    not looked at (a single node started on its own)."""
    config = read_config(path)
    result: dict[str, dict[str, Value]] = {}
    for section in config:
        name = str(section).rsplit("/", 1)[-1]
        if only is not None and name != only:
            continue
        if name not in nodes:
            raise config.error(str(section), f"unknown node; {closest(name, list(nodes))}")
        entry = config.node(section)
        extra = [key for key in entry if key != "ros__parameters"]
        if extra:
            raise entry.error(str(extra[0]), "unknown key; a node's section holds 'ros__parameters' only")
        parameters = entry.raw("ros__parameters")
        if not isinstance(parameters, Mapping):
            raise entry.error("ros__parameters", f"expected a mapping of parameters, got {parameters!r}")
        result[name] = check_parameters(nodes[name], parameters, f"{path}: {section}")
    return result
