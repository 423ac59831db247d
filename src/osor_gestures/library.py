"""The gesture library: named sets of joint-angle targets, read from YAML and validated.

A gesture gives each finger a *posture* (named proximal/distal angles) and may set single joints
explicitly; any joint it leaves out rests (its chamber vented, the joint at its printed pre-bend).
Angles in the file are degrees of flexion from straight (see osor_msgs_py.layout); here radians.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_config import ConfigError, ConfigNode, load_config
from osor_msgs_py.layout import FINGERS, JOINT_NAMES, NUM_JOINTS, joint_index

GESTURE_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
RESERVED_NAMES = frozenset({"list"})
_PARTS = ("proximal", "distal")


@dataclass(frozen=True)
class Gesture:
    """One named gesture: a target angle per joint (NaN = rest) and a description."""

    name: str
    description: str
    target_rad: np.ndarray  # (12,), NaN where the joint rests

    def resolved_targets(self, rest_angle_rad: np.ndarray) -> np.ndarray:
        """Targets with resting joints replaced by their rest angles."""
        return np.where(np.isnan(self.target_rad), rest_angle_rad, self.target_rad)


def _postures(node: ConfigNode) -> dict[str, tuple[float, float]]:
    postures = {}
    for name in node:
        entry = node.node(name)
        postures[name] = tuple(entry.number(part, low=-90.0, high=270.0) for part in _PARTS)
    return postures


def _gesture(name: str, node: ConfigNode, postures: dict[str, tuple[float, float]]) -> Gesture:
    if not GESTURE_NAME.match(name) or name in RESERVED_NAMES:
        raise node.error(
            "", f"gesture name {name!r} must match {GESTURE_NAME.pattern} and not be one of {sorted(RESERVED_NAMES)}"
        )
    target_deg = np.full(NUM_JOINTS, np.nan)
    if "fingers" in node:
        fingers = node.node("fingers")
        for finger in fingers:
            if finger not in FINGERS:
                raise fingers.error(finger, f"unknown finger; valid: {', '.join(FINGERS)}")
            posture = fingers.string(finger)
            if posture not in postures:
                raise fingers.error(finger, f"unknown posture {posture!r}; defined: {', '.join(postures)}")
            for part, angle in zip(_PARTS, postures[posture], strict=True):
                target_deg[joint_index(f"{finger}_{part}")] = angle
    if "joints" in node:
        joints = node.node("joints")
        for joint in joints:
            if joint not in JOINT_NAMES:
                raise joints.error(joint, f"unknown joint; valid: {', '.join(JOINT_NAMES)}")
            target_deg[joint_index(joint)] = joints.number(joint, low=-90.0, high=270.0)
    description = node.string("description") if "description" in node else ""
    return Gesture(name, description, np.deg2rad(target_deg))


@dataclass(frozen=True)
class GestureLibrary:
    gestures: dict[str, Gesture]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.gestures)

    def __getitem__(self, name: str) -> Gesture:
        try:
            return self.gestures[name]
        except KeyError:
            raise KeyError(f"unknown gesture {name!r}; known: {', '.join(self.gestures)}") from None


def load_gesture_library(path: Path | None = None) -> GestureLibrary:
    """Read a gesture file (default ``config/gestures.yaml``); errors name the key and the value."""
    config = load_config(path.name, path.parent) if path else load_config("gestures.yaml")
    postures = _postures(config.node("postures"))
    gestures_node = config.node("gestures")
    gestures = {name: _gesture(name, gestures_node.node(name), postures) for name in gestures_node}
    config.check_unknown_keys()
    if not gestures:
        raise ConfigError(f"{config.source}: gestures: no gesture defined")
    return GestureLibrary(gestures)
