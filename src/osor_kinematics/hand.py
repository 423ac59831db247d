"""Forward kinematics of the hand's segment tree: 13 segment poses from 12 joint angles.

Joint j attaches its child to its parent with a fixed rotation ``A_j`` (from ``kinematics.yaml``) and
then rotates it about the child's +y axis: ``R_child = R_parent @ A_j @ rot_y(q_j)``. The child's
origin (its hinge) sits at ``origin_j`` in the parent frame; each IMU sits at a fixed point of its
segment. The tree has three levels below the palm base, so the whole hand is three batched matrix
products. Every function takes any number of leading (e.g. time) axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_config import load_config
from osor_msgs_py.layout import FINGERS, IMU_NAMES, JOINT_CHILD_IMU, JOINT_NAMES, JOINT_PARENT_IMU, NUM_IMUS, NUM_JOINTS

from .rotations import from_yaw_pitch_roll, rot_y

GRAVITY_WORLD_M_S2 = np.array([0.0, 0.0, -9.80665])
STANDARD_GRAVITY_M_S2 = float(-GRAVITY_WORLD_M_S2[2])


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
    """Fixed geometry of the segment tree and of the IMUs on it."""

    attach: np.ndarray  # (12, 3, 3) parent -> joint frame at zero angle
    palm_base_in_world: np.ndarray  # (3, 3) world from palm base: identity as loaded; sim.yaml mounts it
    joint_origin_m: np.ndarray  # (12, 3) hinge of each joint in its parent's frame
    imu_position_m: np.ndarray  # (13, 3) each IMU in its segment's frame
    imu_mounting: np.ndarray  # (13, 3, 3) segment-from-sensor rotation of each IMU
    fingertip_m: np.ndarray  # (5, 3) each finger's tip in its distal segment's frame, FINGERS order
    segment_radius_m: float  # half a segment's thickness around its hinge-to-hinge (or tip) line

    def __post_init__(self) -> None:
        object.__setattr__(self, "_levels", _tree_levels())
        object.__setattr__(self, "_distal", np.array([IMU_NAMES.index(f"{f}_distal") for f in FINGERS]))

    @property
    def levels(self) -> tuple[np.ndarray, ...]:
        """Joint indices by depth in the tree: each joint's parent segment moves only with joints
        of earlier levels."""
        return self._levels

    def segment_orientations(self, angle_rad: np.ndarray, palm_base_in_world: np.ndarray | None = None) -> np.ndarray:
        """World-from-segment rotations of the 13 segments, shape (..., 13, 3, 3)."""
        return self.segment_motion(angle_rad, None, palm_base_in_world)[0]

    def segment_angular_velocities(self, angle_rad: np.ndarray, velocity_rad_s: np.ndarray) -> np.ndarray:
        """Angular velocity of each segment in its own frame (palm base at rest), shape (..., 13, 3)."""
        return self.segment_motion(angle_rad, velocity_rad_s)[1]

    def segment_motion(
        self,
        angle_rad: np.ndarray,
        velocity_rad_s: np.ndarray | None,
        palm_base_in_world: np.ndarray | None = None,
        palm_base_rate_rad_s: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Orientations (..., 13, 3, 3) and, given joint rates, body angular velocities (..., 13, 3).

        ``palm_base_rate_rad_s`` is the palm base's own angular velocity in its frame (wrist motion).
        """
        angle_rad = np.asarray(angle_rad, dtype=np.float64)
        batch = angle_rad.shape[:-1]
        joint_rotation = self.attach @ rot_y(angle_rad)
        world = np.empty((*batch, NUM_IMUS, 3, 3))
        world[..., 0, :, :] = self.palm_base_in_world if palm_base_in_world is None else palm_base_in_world
        omega = None
        if velocity_rad_s is not None:
            omega = np.zeros((*batch, NUM_IMUS, 3))
            if palm_base_rate_rad_s is not None:
                omega[..., 0, :] = palm_base_rate_rad_s
        for level in self._levels:  # 3 levels: palm joints and base fingers, then the rest
            parents, children = JOINT_PARENT_IMU[level], JOINT_CHILD_IMU[level]
            rotation = joint_rotation[..., level, :, :]
            world[..., children, :, :] = world[..., parents, :, :] @ rotation
            if omega is not None:
                child = (omega[..., parents, None, :] @ rotation)[..., 0, :]  # R^T omega_parent
                child[..., 1] += velocity_rad_s[..., level]
                omega[..., children, :] = child
        return world, omega

    def segment_origins(self, world_from_segment: np.ndarray) -> np.ndarray:
        """World positions of the 13 segment origins (hinges) relative to the palm base origin, (..., 13, 3)."""
        origin = np.zeros((*world_from_segment.shape[:-3], NUM_IMUS, 3))
        for level in self._levels:
            parents, children = JOINT_PARENT_IMU[level], JOINT_CHILD_IMU[level]
            offset = (world_from_segment[..., parents, :, :] @ self.joint_origin_m[level, :, None])[..., 0]
            origin[..., children, :] = origin[..., parents, :] + offset
        return origin

    def imu_positions(self, world_from_segment: np.ndarray) -> np.ndarray:
        """World positions of the 13 IMUs relative to the palm base origin, shape (..., 13, 3)."""
        origin = self.segment_origins(world_from_segment)
        return origin + (world_from_segment @ self.imu_position_m[:, :, None])[..., 0]

    def fingertip_positions(self, angle_rad: np.ndarray) -> np.ndarray:
        """World positions of the 5 fingertips (FINGERS order) relative to the palm base origin, (..., 5, 3)."""
        return self._fingertips(self.segment_orientations(angle_rad))

    def _fingertips(self, world_from_segment: np.ndarray) -> np.ndarray:
        origin = self.segment_origins(world_from_segment)[..., self._distal, :]
        return origin + (world_from_segment[..., self._distal, :, :] @ self.fingertip_m[:, :, None])[..., 0]

    def fingertip_pads(self, angle_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where each fingertip touches what it presses: the point of its surface on the palm side
        (-z of the distal segment, the way the finger flexes), ``segment_radius_m`` below the tip,
        and the outward normal there; world positions relative to the palm base origin, (..., 5, 3)
        each, FINGERS order."""
        world = self.segment_orientations(angle_rad)
        normal = -world[..., self._distal, :, :][..., 2]
        return self._fingertips(world) + self.segment_radius_m * normal, normal


def load_hand_kinematics(directory: Path | None = None) -> HandKinematics:
    """Geometry from ``kinematics.yaml``: attachment rotations, hinge positions, IMU poses; the palm
    base frame is the world's (how a hand is mounted is the simulated world's: ``sim.yaml``)."""
    config = load_config("kinematics.yaml", directory)

    def per_name(key: str, names: tuple[str, ...], what: str) -> np.ndarray:
        table = config.node(key)
        unknown = sorted(set(table.keys()) - set(names))
        if unknown:
            raise table.error(unknown[0], f"unknown {what}; valid: {', '.join(names)}")
        return np.array([table.numbers(name, length=3) for name in names])

    attach = from_yaw_pitch_roll(np.deg2rad(per_name("joint_attach_yaw_pitch_roll_deg", JOINT_NAMES, "joint")))
    origin_m = per_name("joint_origin_mm", JOINT_NAMES, "joint") * 1e-3
    imu_position_m = per_name("imu_position_mm", IMU_NAMES, "IMU") * 1e-3
    mounting = from_yaw_pitch_roll(np.deg2rad(per_name("imu_mounting_yaw_pitch_roll_deg", IMU_NAMES, "IMU")))
    fingertip_m = per_name("fingertip_mm", FINGERS, "finger") * 1e-3
    radius_m = config.number("segment_radius_mm", low=1.0, high=30.0) * 1e-3
    config.check_unknown_keys(
        elsewhere={"palm_base_yaw_pitch_roll_deg": "sim.yaml's mounting_yaw_pitch_roll_deg (the simulated hand's)"}
    )
    return HandKinematics(attach, np.eye(3), origin_m, imu_position_m, mounting, fingertip_m, radius_m)
