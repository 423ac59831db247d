"""The gesture library: named sets of joint-angle targets, read from YAML and validated.

A gesture gives each finger a *posture* (named proximal/distal angles), may set single joints
explicitly, and may be an *opposition*: the thumb's pad brought to a fingertip's pad (or to a gap
from it, for a ball), solved from the kinematics (oppositions.py). Any joint it leaves out rests
(its chamber vented, the joint at its printed pre-bend). Every target must lie within the joint's
reach over the pressure limits, per the actuator model; an error names the gesture and the joint.
Angles in the file are degrees of flexion from straight (see osor_msgs_py.layout); here radians.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_actuator import HandModel, load_hand_model
from osor_config import ConfigError, ConfigNode, load_config
from osor_config.table_cache import cached_arrays
from osor_kinematics import HandKinematics, load_hand_kinematics
from osor_msgs_py.layout import (
    DEFAULT_MAX_PRESSURE_PA,
    DEFAULT_MIN_PRESSURE_PA,
    FINGERS,
    JOINT_NAMES,
    NUM_JOINTS,
    joint_index,
)

from .oppositions import HeldAngles, opposition_joints, solve_opposition

GESTURE_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
RESERVED_NAMES = frozenset({"list", "command"})
#: What a gesture is, for listing: the basic hand states, the number gestures, the thumb-to-fingertip
#: oppositions, the manufacturing-taxonomy grasps, pinches, and palm-only grasps.
KINDS = ("basic", "number", "opposition", "grasp", "pinch", "palm")
#: Solved oppositions stay this far inside each joint's nominal reach, and need no more than this
#: share of the pressure limits, so that a stiffer print (the modulus varies by several per cent)
#: still gets there.
OPPOSITION_MARGIN_RAD = np.deg2rad(5.0)
OPPOSITION_PRESSURE_SHARE = 0.9
#: A solved opposition may leave the tips this far from the wanted gap.
OPPOSITION_TOLERANCE_M = 3e-3
_PARTS = ("proximal", "distal")


@dataclass(frozen=True)
class Gesture:
    """One named gesture: a target angle per joint (NaN = rest), a description and its kind."""

    name: str
    description: str
    target_rad: np.ndarray  # (12,), NaN where the joint rests
    kind: str = "basic"

    def resolved_targets(self, rest_angle_rad: np.ndarray) -> np.ndarray:
        """Targets with resting joints replaced by their rest angles."""
        return np.where(np.isnan(self.target_rad), rest_angle_rad, self.target_rad)


def _postures(node: ConfigNode) -> dict[str, tuple[float, float]]:
    postures = {}
    for name in node:
        entry = node.node(name)
        postures[name] = tuple(entry.number(part, low=-90.0, high=270.0) for part in _PARTS)
    return postures


@dataclass
class Reach:
    """Each joint's angle range over the pressure limits (rad), and what solving needs."""

    low_rad: np.ndarray
    high_rad: np.ndarray
    model: HandModel
    kinematics: HandKinematics

    @classmethod
    def of(cls, model: HandModel, kinematics: HandKinematics) -> Reach:
        low = model.equilibrium(np.full(NUM_JOINTS, DEFAULT_MIN_PRESSURE_PA)).angle_rad
        high = model.equilibrium(np.full(NUM_JOINTS, DEFAULT_MAX_PRESSURE_PA)).angle_rad
        return cls(np.minimum(low, high), np.maximum(low, high), model, kinematics)

    @functools.cached_property
    def held(self) -> HeldAngles:
        """The table of angle pairs held within the opposition margins (built on first use)."""
        margin = OPPOSITION_MARGIN_RAD
        limits = (
            OPPOSITION_PRESSURE_SHARE * DEFAULT_MIN_PRESSURE_PA,
            OPPOSITION_PRESSURE_SHARE * DEFAULT_MAX_PRESSURE_PA,
        )
        return HeldAngles(self.model, self.low_rad + margin, self.high_rad - margin, limits)


def _opposition(node: ConfigNode, reach: Reach, target_deg: np.ndarray) -> None:
    finger = node.string("finger")
    if finger not in FINGERS[:-1]:
        raise node.error("finger", f"{finger!r}: the thumb opposes one of {', '.join(FINGERS[:-1])}")
    gap_m = node.number("gap_mm", low=0.0, high=150.0) * 1e-3 if "gap_mm" in node else 0.0
    node.check_unknown_keys()
    margin = OPPOSITION_MARGIN_RAD

    def solve() -> dict[str, np.ndarray]:
        angles, error_m = solve_opposition(
            reach.kinematics,
            reach.held,
            finger,
            low_rad=reach.low_rad + margin,
            high_rad=reach.high_rad - margin,
            gap_m=gap_m,
        )
        return {"angles_rad": angles, "error_m": np.array(error_m)}

    # The solve depends on the model (the reach and the held angles follow from it), the kinematics,
    # the finger and the gap; its settings are in the code, which is part of every key.
    solved = cached_arrays("opposition", (reach.model, reach.kinematics, finger, gap_m), solve)
    angles, error_m = solved["angles_rad"], float(solved["error_m"])
    if error_m > OPPOSITION_TOLERANCE_M:
        raise node.error("finger", f"the thumb's pad comes no closer than {error_m * 1e3:.1f} mm to the wanted gap")
    moved = opposition_joints(finger)
    target_deg[moved] = np.rad2deg(angles[moved])


def _gesture(name: str, node: ConfigNode, postures: dict[str, tuple[float, float]], reach: Reach) -> Gesture:
    if not GESTURE_NAME.match(name) or name in RESERVED_NAMES:
        raise node.error(
            "", f"gesture name {name!r} must match {GESTURE_NAME.pattern} and not be one of {sorted(RESERVED_NAMES)}"
        )
    kind = node.string("kind") if "kind" in node else "basic"
    if kind not in KINDS:
        raise node.error("kind", f"unknown kind {kind!r}; valid: {', '.join(KINDS)}")
    target_deg = np.full(NUM_JOINTS, np.nan)
    if "opposition" in node:
        _opposition(node.node("opposition"), reach, target_deg)
    solved = ~np.isnan(target_deg)
    source = {int(i): "opposition" for i in np.flatnonzero(solved)}  # where each target was set
    if "fingers" in node:
        fingers = node.node("fingers")
        for finger in fingers:
            if finger not in FINGERS:
                raise fingers.error(finger, f"unknown finger; valid: {', '.join(FINGERS)}")
            posture = fingers.string(finger)
            if posture not in postures:
                raise fingers.error(finger, f"unknown posture {posture!r}; defined: {', '.join(postures)}")
            for part, angle in zip(_PARTS, postures[posture], strict=True):
                index = joint_index(f"{finger}_{part}")
                if solved[index]:
                    raise fingers.error(finger, f"the opposition already sets {finger}_{part}")
                target_deg[index] = angle
                source[index] = f"fingers.{finger}"
    if "joints" in node:
        joints = node.node("joints")
        for joint in joints:
            if joint not in JOINT_NAMES:
                raise joints.error(joint, f"unknown joint; valid: {', '.join(JOINT_NAMES)}")
            if solved[joint_index(joint)]:
                raise joints.error(joint, "the opposition already sets this joint")
            target_deg[joint_index(joint)] = joints.number(joint, low=-90.0, high=270.0)
            source[joint_index(joint)] = f"joints.{joint}"
    low_deg, high_deg = np.rad2deg(reach.low_rad), np.rad2deg(reach.high_rad)
    for index in np.flatnonzero(~np.isnan(target_deg) & ((target_deg < low_deg) | (target_deg > high_deg))):
        raise node.error(
            source[int(index)],
            f"{JOINT_NAMES[index]} at {target_deg[index]:.1f} deg is beyond the joint's reach "
            f"{low_deg[index]:.1f}..{high_deg[index]:.1f} deg",
        )
    description = node.string("description") if "description" in node else ""
    return Gesture(name, description, np.deg2rad(target_deg), kind)


@dataclass(frozen=True)
class SequenceStep:
    """One gesture of a sequence: moved to over ``transition_s`` (None: the node's default), then
    held ``hold_s`` once its move has settled."""

    gesture: str
    hold_s: float
    transition_s: float | None = None


@dataclass(frozen=True)
class Sequence:
    """Named gestures in order, answered as one call once the last has settled."""

    name: str
    description: str
    steps: tuple[SequenceStep, ...]


def _sequence(name: str, node: ConfigNode, gestures: dict[str, Gesture]) -> Sequence:
    if not GESTURE_NAME.match(name) or name in RESERVED_NAMES:
        raise node.error("", f"sequence name {name!r} must match {GESTURE_NAME.pattern}")
    if name in gestures:
        raise node.error("", f"{name!r} is a gesture's name too: a service name can be only one")
    hold_s = node.number("hold_s", low=0.0, high=600.0) if "hold_s" in node else 0.5
    items = node.raw("steps")
    if not isinstance(items, list) or not items:
        raise node.error("steps", "expected a list of gesture names or {gesture, hold_s, transition_s} mappings")
    steps = []
    for position, item in enumerate(items):
        where = f"steps[{position}]"
        if isinstance(item, str):
            step = SequenceStep(item, hold_s)
        elif isinstance(item, dict):
            entry = ConfigNode(item, node.source, f"{node.path}.{where}")
            step = SequenceStep(
                entry.string("gesture"),
                entry.number("hold_s", low=0.0, high=600.0) if "hold_s" in entry else hold_s,
                entry.number("transition_s", low=0.0, high=10.0) if "transition_s" in entry else None,
            )
            entry.check_unknown_keys()
        else:
            raise node.error(where, f"expected a gesture name or a mapping, got {item!r}")
        if step.gesture not in gestures:
            raise node.error(where, f"unknown gesture {step.gesture!r}")
        steps.append(step)
    description = node.string("description") if "description" in node else ""
    return Sequence(name, description, tuple(steps))


@dataclass(frozen=True)
class GestureLibrary:
    gestures: dict[str, Gesture]
    sequences: dict[str, Sequence] = dataclasses.field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.gestures)

    def __getitem__(self, name: str) -> Gesture:
        try:
            return self.gestures[name]
        except KeyError:
            raise KeyError(f"unknown gesture {name!r}; known: {', '.join(self.gestures)}") from None


def load_gesture_library(
    path: Path | None = None, *, model: HandModel | None = None, kinematics: HandKinematics | None = None
) -> GestureLibrary:
    """Read a gesture file (default ``config/gestures.yaml``); errors name the key and the value.

    Reach and oppositions come from ``model`` and ``kinematics`` (default: the configuration's)."""
    config = load_config(path.name, path.parent) if path else load_config("gestures.yaml")
    model = load_hand_model() if model is None else model
    kinematics = load_hand_kinematics() if kinematics is None else kinematics
    reach = Reach.of(model, kinematics)
    postures = _postures(config.node("postures"))
    gestures_node = config.node("gestures")
    gestures = {name: _gesture(name, gestures_node.node(name), postures, reach) for name in gestures_node}
    sequences = {}
    if "sequences" in config:
        sequences_node = config.node("sequences")
        sequences = {name: _sequence(name, sequences_node.node(name), gestures) for name in sequences_node}
    config.check_unknown_keys()
    if not gestures:
        raise ConfigError(f"{config.source}: gestures: no gesture defined")
    return GestureLibrary(gestures, sequences)
