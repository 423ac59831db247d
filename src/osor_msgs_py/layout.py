"""The OSOR hand's layout: joints, chambers, IMUs and palm regions.

This module is the single source of truth for *what* the hand has and in which order. Every other
module indexes arrays by the orders defined here and never restates these tables.

Conventions (stated once, used everywhere):

* **Order.** Joint ``i`` is driven by chamber ``i``, which is valve-controller channel ``i``. The order
  follows the paper's Fig. 6 channel layout: 5 channels in the left palm region (pinky, ring, left
  palm), 4 in the middle palm region (middle, index), 3 in the right palm region (thumb, right palm).
* **Joint angle.** Flexion of the child segment relative to its parent, about the joint's hinge axis,
  in radians, positive toward the palm. 0 rad is the straight (flat) pose; the vented hand rests at the
  printed pre-bend (about 45 deg per finger joint). Angles are continuous, not wrapped to +-pi.
* **Pressure.** Gauge pressure in pascals (0 Pa = atmosphere, negative = vacuum).
* **Segment frames.** x points distally along the segment, z out of the back of the hand (dorsal),
  y = z x x (toward the thumb side on the palm base of this right hand). Each joint rotates its child
  about the child frame's +y axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np


class PalmRegion(StrEnum):
    """Kinematic regions of the palm (paper Sec. II-D, Fig. 2c and Fig. 6b)."""

    LEFT = "left_palm"  # metacarpals V and IV: pinky, ring and the left palm actuator
    MIDDLE = "middle_palm"  # metacarpals III and II: middle and index fingers
    RIGHT = "right_palm"  # metacarpal I: thumb and the right palm actuator


class ChamberKind(StrEnum):
    """Which AOB chamber type drives a joint (paper Sec. II-B/C)."""

    FINGER_PROXIMAL = "finger_proximal"  # actuation chamber of the AOB-D unit
    FINGER_DISTAL = "finger_distal"  # AOB-S unit, fed together with the AOB-D ventilation chamber
    PALM = "palm"  # wide AOB-S unit


FINGERS: tuple[str, ...] = ("pinky", "ring", "middle", "index", "thumb")

#: The segment (and IMU) that carries each finger's proximal joint.
FINGER_BASE_SEGMENT: dict[str, str] = {
    "pinky": "left_palm",
    "ring": "left_palm",
    "middle": "palm_base",
    "index": "palm_base",
    "thumb": "right_palm",
}

_REGION_OF_SEGMENT = {
    "left_palm": PalmRegion.LEFT,
    "palm_base": PalmRegion.MIDDLE,
    "right_palm": PalmRegion.RIGHT,
}


@dataclass(frozen=True)
class JointSpec:
    """One joint: its name, the chamber (= channel) driving it and the two IMUs that measure it."""

    index: int
    name: str
    kind: ChamberKind
    region: PalmRegion
    parent_segment: str
    child_segment: str

    @property
    def chamber(self) -> str:
        """Chamber name; each chamber is named after the joint it drives."""
        return self.name

    @property
    def channel(self) -> int:
        """Valve-controller channel number (0-based)."""
        return self.index


def _build_joints() -> tuple[JointSpec, ...]:
    rows: list[tuple[str, ChamberKind, str, str]] = []
    for finger in ("pinky", "ring"):
        base = FINGER_BASE_SEGMENT[finger]
        rows.append((f"{finger}_proximal", ChamberKind.FINGER_PROXIMAL, base, f"{finger}_proximal"))
        rows.append((f"{finger}_distal", ChamberKind.FINGER_DISTAL, f"{finger}_proximal", f"{finger}_distal"))
    rows.append(("left_palm", ChamberKind.PALM, "palm_base", "left_palm"))
    for finger in ("middle", "index", "thumb"):
        base = FINGER_BASE_SEGMENT[finger]
        rows.append((f"{finger}_proximal", ChamberKind.FINGER_PROXIMAL, base, f"{finger}_proximal"))
        rows.append((f"{finger}_distal", ChamberKind.FINGER_DISTAL, f"{finger}_proximal", f"{finger}_distal"))
    rows.append(("right_palm", ChamberKind.PALM, "palm_base", "right_palm"))
    joints = []
    for index, (name, kind, parent, child) in enumerate(rows):
        region_segment = child if kind is ChamberKind.PALM else FINGER_BASE_SEGMENT[name.split("_")[0]]
        joints.append(JointSpec(index, name, kind, _REGION_OF_SEGMENT[region_segment], parent, child))
    return tuple(joints)


JOINTS: tuple[JointSpec, ...] = _build_joints()
JOINT_NAMES: tuple[str, ...] = tuple(j.name for j in JOINTS)
CHAMBER_NAMES: tuple[str, ...] = tuple(j.chamber for j in JOINTS)
NUM_JOINTS = len(JOINTS)
NUM_CHAMBERS = NUM_JOINTS
#: The label of the one dimension of a chamber Float64MultiArray's layout.
CHAMBER_DIMENSION_LABEL = "chamber"

#: The 13 IMUs, one per rigid segment, in telemetry order. The palm base is the root segment.
IMU_NAMES: tuple[str, ...] = (
    "palm_base",
    "left_palm",
    "right_palm",
    *(f"{finger}_{part}" for finger in FINGERS for part in ("proximal", "distal")),
)
NUM_IMUS = len(IMU_NAMES)

_IMU_INDEX = {name: i for i, name in enumerate(IMU_NAMES)}
#: For joint i, the IMU on its parent segment and on its child segment (int arrays of length 12).
JOINT_PARENT_IMU = np.array([_IMU_INDEX[j.parent_segment] for j in JOINTS], dtype=np.intp)
JOINT_CHILD_IMU = np.array([_IMU_INDEX[j.child_segment] for j in JOINTS], dtype=np.intp)

#: Channels per palm region, as in the paper's Fig. 6(b): 5 left, 4 middle, 3 right.
REGION_CHANNELS: dict[PalmRegion, tuple[int, ...]] = {
    region: tuple(j.channel for j in JOINTS if j.region is region) for region in PalmRegion
}

#: Default chamber pressure limits, gauge, from the paper's test range (Sec. V-B: -50 to 140 kPa).
DEFAULT_MIN_PRESSURE_PA = -50_000.0
DEFAULT_MAX_PRESSURE_PA = 140_000.0


def coupled_chambers(joint: int) -> tuple[int, ...]:
    """The chambers whose pressures set a joint's angle: its finger's two (the distal unit is fed
    together with the proximal unit's ventilation chamber), or a palm joint's own."""
    spec = JOINTS[joint]
    if spec.kind is ChamberKind.PALM:
        return (joint,)
    finger = spec.name.split("_")[0]
    return tuple(j.index for j in JOINTS if j.kind is not ChamberKind.PALM and j.name.split("_")[0] == finger)


def joint_index(name: str) -> int:
    """Index of a joint (or chamber) by name; raises KeyError naming the valid choices."""
    try:
        return JOINT_NAMES.index(name)
    except ValueError:
        raise KeyError(f"unknown joint {name!r}; valid joints: {', '.join(JOINT_NAMES)}") from None
