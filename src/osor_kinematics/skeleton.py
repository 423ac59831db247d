"""The hand drawn as line strips from its kinematics: for pictures and RViz/Foxglove markers.

Strips, in the palm base frame (m): the palm (wrist, the hinges of the left palm, middle, index and
right palm, back to the wrist), each palm flap from its hinge to the base of its fingers, and each
finger from its base through its two hinges to its tip.
"""

from __future__ import annotations

import numpy as np

from osor_msgs_py.layout import FINGER_BASE_SEGMENT, FINGERS, IMU_NAMES

from .hand import HandKinematics

_SEGMENT = {name: index for index, name in enumerate(IMU_NAMES)}


def hand_strips(kinematics: HandKinematics, angle_rad: np.ndarray) -> list[np.ndarray]:
    """Line strips (each (k, 3), palm base frame, m) of the hand at ``angle_rad`` (12,)."""
    world = kinematics.segment_orientations(angle_rad)
    origin = kinematics.segment_origins(world)
    tips = kinematics.fingertip_positions(angle_rad)
    at = {name: origin[index] for name, index in _SEGMENT.items()}
    strips = [
        np.array([at["palm_base"], at["left_palm"], at["middle_proximal"], at["index_proximal"], at["right_palm"]])
    ]
    strips[0] = np.vstack([strips[0], strips[0][:1]])
    strips.append(np.array([at["left_palm"], at["pinky_proximal"], at["ring_proximal"]]))
    strips.append(np.array([at["right_palm"], at["thumb_proximal"]]))
    for finger, tip in zip(FINGERS, tips, strict=True):
        base = at[FINGER_BASE_SEGMENT[finger]] if finger in ("middle", "index") else at[f"{finger}_proximal"]
        strips.append(np.array([base, at[f"{finger}_proximal"], at[f"{finger}_distal"], tip]))
    return strips
