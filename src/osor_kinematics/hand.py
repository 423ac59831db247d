"""Forward kinematics of the hand's segment tree: 13 segment orientations from 12 joint angles.

Joint j attaches its child to its parent with a fixed rotation ``A_j`` (from ``kinematics.yaml``) and
then rotates it about the child's +y axis: ``R_child = R_parent @ A_j @ rot_y(q_j)``. The tree has
three levels below the palm base, so the whole hand is three batched matrix products.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_config import load_config
from osor_msgs_py.layout import IMU_NAMES, JOINT_CHILD_IMU, JOINT_NAMES, JOINT_PARENT_IMU, NUM_IMUS, NUM_JOINTS

from .rotations import from_yaw_pitch_roll, rot_y

GRAVITY_WORLD_M_S2 = np.array([0.0, 0.0, -9.80665])


def _tree_levels() -> tuple[np.ndarray, ...]:
    """Joint indices grouped so that every parent segment is placed before its children."""
    placed = {IMU_NAMES.index("palm_base")}
    remaining = set(range(NUM_JOINTS))
    levels = []
    while remaining:
        level = sorted(j for j in remaining if JOINT_PARENT_IMU[j] in placed)
        levels.append(np.array(level, dtype=np.intp))
        placed |= {int(JOINT_CHILD_IMU[j]) for j in level}
        remaining -= set(level)
    return tuple(levels)


@dataclass(frozen=True)
class HandKinematics:
    """Fixed geometry of the segment tree."""

    attach: np.ndarray  # (12, 3, 3) parent -> joint frame at zero angle
    palm_base_in_world: np.ndarray  # (3, 3)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_levels", _tree_levels())

    def segment_orientations(self, angle_rad: np.ndarray, palm_base_in_world: np.ndarray | None = None) -> np.ndarray:
        """World-from-segment rotations of the 13 segments, shape (13, 3, 3)."""
        return self.segment_motion(angle_rad, None, palm_base_in_world)[0]

    def segment_angular_velocities(self, angle_rad: np.ndarray, velocity_rad_s: np.ndarray) -> np.ndarray:
        """Angular velocity of each segment in its own frame (palm base at rest), shape (13, 3)."""
        return self.segment_motion(angle_rad, velocity_rad_s)[1]

    def segment_motion(
        self, angle_rad: np.ndarray, velocity_rad_s: np.ndarray | None, palm_base_in_world: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Orientations (13, 3, 3) and, given joint rates, body angular velocities (13, 3), in one pass."""
        joint_rotation = self.attach @ rot_y(angle_rad)
        world = np.empty((NUM_IMUS, 3, 3))
        world[0] = self.palm_base_in_world if palm_base_in_world is None else palm_base_in_world
        omega = None if velocity_rad_s is None else np.zeros((NUM_IMUS, 3))
        for level in self._levels:  # 3 levels: palm joints and base fingers, then the rest
            parents, children = JOINT_PARENT_IMU[level], JOINT_CHILD_IMU[level]
            world[children] = world[parents] @ joint_rotation[level]
            if omega is not None:
                child = (omega[parents][:, None, :] @ joint_rotation[level])[:, 0]  # R^T @ omega_parent
                child[:, 1] += velocity_rad_s[level]
                omega[children] = child
        return world, omega


def load_hand_kinematics(directory: Path | None = None) -> HandKinematics:
    """Geometry from ``kinematics.yaml``: one attachment rotation per joint and the palm pose."""
    config = load_config("kinematics.yaml", directory)
    attach = config.node("joint_attach_yaw_pitch_roll_deg")
    unknown = sorted(set(attach.keys()) - set(JOINT_NAMES))
    if unknown:
        raise attach.error(unknown[0], f"unknown joint; valid joints: {', '.join(JOINT_NAMES)}")
    angles = np.deg2rad([attach.numbers(name, length=3) for name in JOINT_NAMES])
    palm = np.deg2rad(config.numbers("palm_base_yaw_pitch_roll_deg", length=3))
    return HandKinematics(from_yaw_pitch_roll(angles), from_yaw_pitch_roll(palm))
