"""Typed, path-aware access to YAML configuration.

Every error names the file, the dotted key path and the offending value, so a bad config is
rejected when the objects that use it are built, never later in a hot loop.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

CONFIG_DIR_ENV = "OSOR_CONFIG_DIR"


class ConfigError(ValueError):
    """A configuration file or value is missing or invalid."""


def config_dir() -> Path:
    """The configuration folder: ``$OSOR_CONFIG_DIR`` if set, else ``config/`` of this checkout."""
    override = os.environ.get(CONFIG_DIR_ENV)
    path = Path(override) if override else Path(__file__).resolve().parents[2] / "config"
    if not path.is_dir():
        raise ConfigError(f"configuration folder {path} does not exist (set {CONFIG_DIR_ENV} to point at one)")
    return path


class ConfigNode:
    """A mapping read from YAML that remembers where it came from."""

    def __init__(self, data: Any, source: str, path: str = "") -> None:
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: {path or 'top level'} must be a mapping, got {type(data).__name__}")
        self._data = data
        self.source = source
        self.path = path

    def _key_path(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, message: str) -> ConfigError:
        """A ConfigError for ``key`` of this node."""
        return ConfigError(f"{self.source}: {self._key_path(key)}: {message}")

    def __contains__(self, key: str) -> bool:
        return key in self._data

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def keys(self) -> Iterator[str]:
        return iter(self._data)

    def raw(self, key: str) -> Any:
        if key not in self._data:
            raise self.error(key, "missing")
        return self._data[key]

    def node(self, key: str) -> ConfigNode:
        return ConfigNode(self.raw(key), self.source, self._key_path(key))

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


def read_config(path: Path) -> ConfigNode:
    """Read the YAML file at ``path`` as a ConfigNode; unreadable or invalid YAML is a ConfigError."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"cannot read {path}: {error.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML: {error}") from None
    return ConfigNode(data, str(path))
