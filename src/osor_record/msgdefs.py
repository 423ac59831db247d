"""ros2msg schemas: a type's ``.msg`` text followed by every type it depends on, as rosbag2 writes them.

The ROS 2 wheels install ``share/<package>/msg/<Type>.msg`` (and ``.json`` with the RIHS01 type
hashes) under the environment prefix; that is the only source used, so schemas always match the
message types the graph was built against.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import cache
from pathlib import Path

PRIMITIVES = frozenset(
    [
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    ]
)
SEPARATOR = "=" * 80
_ARRAY_OR_BOUND = re.compile(r"(\[[^\]]*\]|<=\d+)+$")


class MessageDefinitionError(LookupError):
    """A message type whose definition cannot be found or parsed."""


def _split_type(type_name: str) -> tuple[str, str]:
    """('sensor_msgs', 'JointState') from 'sensor_msgs/msg/JointState' or 'sensor_msgs/JointState'."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise MessageDefinitionError(f"{type_name!r} is not a message type name like 'pkg/msg/Type'")


def share_dirs() -> list[Path]:
    """Folders searched for ``<package>/msg``: this environment's share/ and AMENT_PREFIX_PATH."""
    prefixes = [Path(sys.prefix)] + [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [prefix / "share" for prefix in prefixes]


def _find(package: str, name: str, suffix: str) -> Path:
    for share in share_dirs():
        path = share / package / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise MessageDefinitionError(f"no {package}/msg/{name}{suffix} under {', '.join(map(str, share_dirs()))}")


def _dependencies(package: str, text: str) -> list[str]:
    """'pkg/Name' of every non-primitive field type, in order of first use."""
    found: list[str] = []
    for raw_line in text.splitlines():
        line = raw_line.split("#", 1)[0].strip()
        if not line:
            continue
        field_type = _ARRAY_OR_BOUND.sub("", line.split()[0])
        if field_type in PRIMITIVES:  # constants are always primitives, so they end here too
            continue
        qualified = field_type if "/" in field_type else f"{package}/{field_type}"
        if qualified not in found:
            found.append(qualified)
    return found


@cache
def message_definition(type_name: str) -> str:
    """The ros2msg schema text of ``type_name`` with all dependencies appended."""
    package, name = _split_type(type_name)
    main_text = _find(package, name, ".msg").read_text(encoding="utf-8")
    sections = [main_text.rstrip("\n")]
    seen = {f"{package}/{name}"}
    pending = _dependencies(package, main_text)
    while pending:
        dependency = pending.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        dep_package, dep_name = _split_type(dependency)
        text = _find(dep_package, dep_name, ".msg").read_text(encoding="utf-8")
        sections.append(f"{SEPARATOR}\nMSG: {dependency}\n{text.rstrip(chr(10))}")
        pending.extend(_dependencies(dep_package, text))
    return "\n".join(sections) + "\n"


@cache
def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of ``type_name`` as the wheels' type-description JSON gives it."""
    package, name = _split_type(type_name)
    document = json.loads(_find(package, name, ".json").read_text(encoding="utf-8"))
    full_name = f"{package}/msg/{name}"
    for entry in document.get("type_hashes", []):
        if entry.get("type_name") == full_name:
            return entry["hash_string"]
    raise MessageDefinitionError(f"no type hash for {full_name} in its type description")
