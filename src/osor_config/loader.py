"""Typed, path-aware access to YAML configuration.

Every error names the file, the dotted key path and the offending value, so a bad config is
rejected when the objects that use it are built, never later in a hot loop. A node remembers which
keys its reader looked up, so :meth:`ConfigNode.check_unknown_keys` can refuse a key nobody reads
(a misspelling would otherwise silently leave the default in force), naming the closest valid one.
A key given twice in one mapping is an error too (YAML readers usually keep the last silently).
"""

from __future__ import annotations

import difflib
import importlib.resources
import math
import os
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import yaml

CONFIG_DIR_ENV = "OSOR_CONFIG_DIR"
#: The package that holds the default configuration (the repository's config/ folder).
DEFAULTS_PACKAGE = "osor_config.defaults"


class ConfigError(ValueError):
    """A configuration file or value is missing or invalid."""


def default_config_dir() -> Path:
    """The configuration that ships with the package."""
    return Path(str(importlib.resources.files(DEFAULTS_PACKAGE)))


def config_dir() -> Path:
    """The configuration folder in use: ``$OSOR_CONFIG_DIR`` if set (``osor --config-dir``), else the
    packaged defaults."""
    override = os.environ.get(CONFIG_DIR_ENV)
    path = Path(override) if override else default_config_dir()
    if not path.is_dir():
        raise ConfigError(f"configuration folder {path} does not exist ({CONFIG_DIR_ENV}={override})")
    return path


class ConfigNode:
    """A mapping read from YAML that remembers where it came from and which keys were looked up."""

    def __init__(self, data: Any, source: str, path: str = "") -> None:
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: {path or 'top level'} must be a mapping, got {type(data).__name__}")
        self._data = data
        self.source = source
        self.path = path
        self._looked_up: set[str] = set()
        self._children: list[ConfigNode] = []

    def _key_path(self, key: str) -> str:
        """``path.key``; the node's own path for the empty key."""
        if not key:
            return self.path or "top level"
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, message: str) -> ConfigError:
        """A ConfigError for ``key`` of this node."""
        return ConfigError(f"{self.source}: {self._key_path(key)}: {message}")

    def __contains__(self, key: str) -> bool:
        self._looked_up.add(key)
        return key in self._data

    def __iter__(self) -> Iterator[str]:
        """The keys, as named by the file (a mapping of user-chosen names: all count as read)."""
        self._looked_up.update(self._data)
        return iter(self._data)

    def keys(self) -> Iterator[str]:
        return iter(self)

    def raw(self, key: str) -> Any:
        self._looked_up.add(key)
        if key not in self._data:
            near = difflib.get_close_matches(key, [str(k) for k in self._data], n=1, cutoff=0.6)
            raise self.error(key, f"missing (the file has {near[0]!r}: a misspelling?)" if near else "missing")
        return self._data[key]

    def overridden(self, overrides: Mapping[str, Any], by: str) -> ConfigNode:
        """This mapping with ``overrides`` on top (nested mappings merge key by key), its errors
        naming ``by`` too."""
        return ConfigNode(merged(self._data, overrides), f"{self.source} with {by}", self.path)

    def node(self, key: str) -> ConfigNode:
        child = ConfigNode(self.raw(key), self.source, self._key_path(key))
        self._children.append(child)
        return child

    def check_unknown_keys(self, also_known: Iterable[str] = (), elsewhere: Mapping[str, str] | None = None) -> None:
        """Refuse any key of this node (and of the nodes read from it) that was never looked up;
        ``also_known``: keys of this node that another reader handles; ``elsewhere``: keys that
        belong in another file, and where (a configuration folder written for another version)."""
        known = self._looked_up | set(also_known)
        for key in self._data:
            if elsewhere and key in elsewhere and key not in known:
                raise self.error(str(key), f"does not belong in this file; it is {elsewhere[key]}")
            if key not in known:
                match = difflib.get_close_matches(str(key), sorted(map(str, known)), n=1, cutoff=0.6)
                hint = f"did you mean {match[0]!r}?" if match else f"valid: {', '.join(sorted(map(str, known)))}"
                raise self.error(str(key), f"unknown key; {hint}")
        for child in self._children:
            child.check_unknown_keys()

    def number(self, key: str, *, low: float = -math.inf, high: float = math.inf) -> float:
        """A finite number within [low, high]."""
        value = self.raw(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, f"expected a finite number, got {value!r}")
        if not low <= value <= high:
            raise self.error(key, f"{value} is outside [{low}, {high}]")
        return float(value)

    def integer(self, key: str, *, low: int | None = None, high: int | None = None) -> int:
        value = self.raw(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {value!r}")
        if (low is not None and value < low) or (high is not None and value > high):
            raise self.error(key, f"{value} is outside [{low}, {high}]")
        return value

    def numbers(self, key: str, *, length: int | None = None) -> list[float]:
        """A list of finite numbers, optionally of a fixed length."""
        value = self.raw(key)
        if not isinstance(value, list):
            raise self.error(key, f"expected a list of numbers, got {value!r}")
        if length is not None and len(value) != length:
            raise self.error(key, f"expected {length} numbers, got {len(value)}")
        bad = [v for v in value if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)]
        if bad:
            raise self.error(key, f"expected finite numbers, got {bad!r}")
        return [float(v) for v in value]

    def boolean(self, key: str) -> bool:
        value = self.raw(key)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value

    def string(self, key: str) -> str:
        value = self.raw(key)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {value!r}")
        return value


def load_config(name: str, directory: Path | None = None) -> ConfigNode:
    """Read ``<directory>/<name>`` (default: :func:`config_dir`) as a ConfigNode."""
    return read_config(Path(directory or config_dir()) / name)


class _UniqueKeyLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """YAML's safe loader (libyaml's parser where PyYAML has it: reading the configuration is a
    large part of every command's start), refusing a key given twice in one mapping."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: set = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_config(path: Path) -> ConfigNode:
    """Read the YAML file at ``path`` as a ConfigNode; unreadable or invalid YAML is a ConfigError."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"cannot read {path}: {error.strerror}") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass: safe
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML: {error}") from None
    return ConfigNode(data, str(path))


def merged(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` on top; nested mappings merge key by key."""
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merged(out[key], value)
        else:
            out[key] = value
    return out
