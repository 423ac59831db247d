"""How each joint sees its two IMUs: which they are, and rotations from their sensor frames into
the joint's frames.

For joint j with parent IMU p and child IMU c, ``parent_from_sensor[j]`` maps
parent-sensor vectors into the joint frame at zero angle (``A_j^T M_p``) and
``child_from_sensor[j]`` maps child-sensor vectors into the child segment frame (``M_c``); the two
frames differ by exactly ``rot_y(q_j)``. The lever arms are each IMU's position relative to the
joint's hinge, in the chip's frame, for removing rotation-induced accelerations. Built from
``kinematics.yaml`` (attachments, positions and IMU mountings), or refined by a calibration
(``osor_estimator.calibration``) or a frames file (``osor_estimator.frames_file``).

All of that belongs to the joint's two segments. Which telemetry slots carry their IMUs is the
topology, ``parent_imu[j]`` and ``child_imu[j]``: by default the layout's (``osor_msgs_py.layout``,
each IMU named after its segment); a hand wired otherwise says so in its frames file
(:meth:`JointFrames.rewired`), and every reader of the frames reads those slots.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from osor_kinematics import HandKinematics
from osor_msgs_py.layout import JOINT_CHILD_IMU, JOINT_NAMES, JOINT_PARENT_IMU, NUM_IMUS, NUM_JOINTS


@dataclass(frozen=True)
class JointFrames:
    parent_from_sensor: np.ndarray  # (12, 3, 3)
    child_from_sensor: np.ndarray  # (12, 3, 3)
    parent_lever_m: np.ndarray  # (12, 3) parent IMU from the hinge, parent chip frame
    child_lever_m: np.ndarray  # (12, 3) child IMU from the hinge, child chip frame
    parent_imu: np.ndarray = field(default_factory=JOINT_PARENT_IMU.copy)  # (12,) telemetry index
    child_imu: np.ndarray = field(default_factory=JOINT_CHILD_IMU.copy)  # (12,)

    def __post_init__(self) -> None:
        for side in ("parent_imu", "child_imu"):
            indexes = np.asarray(getattr(self, side))
            if indexes.shape != (NUM_JOINTS,) or not np.issubdtype(indexes.dtype, np.integer):
                raise ValueError(f"{side} must be {NUM_JOINTS} IMU indexes, got shape {indexes.shape}")
            if indexes.min() < 0 or indexes.max() >= NUM_IMUS:
                raise ValueError(f"{side} must index the {NUM_IMUS} IMUs, got {indexes.tolist()}")
            object.__setattr__(self, side, indexes.astype(np.intp))
        same = np.flatnonzero(self.parent_imu == self.child_imu)
        if same.size:
            raise ValueError(f"joint {JOINT_NAMES[same[0]]} has the same IMU as its parent and its child")

    def joints_of(self, imu: int) -> np.ndarray:
        """The joints (indexes) whose estimate reads IMU ``imu``."""
        return np.flatnonzero((self.parent_imu == imu) | (self.child_imu == imu))

    def rewired(self, parent_imu: np.ndarray, child_imu: np.ndarray) -> JointFrames:
        """The same joints read from other telemetry slots (12 indexes each)."""
        return replace(self, parent_imu=np.asarray(parent_imu), child_imu=np.asarray(child_imu))

    @classmethod
    def from_kinematics(cls, kinematics: HandKinematics, mounting: np.ndarray | None = None) -> JointFrames:
        """Frames from the configured geometry (each segment's IMU in the layout's slot);
        ``mounting`` (13, 3, 3) overrides the IMU mountings."""
        mounting = kinematics.imu_mounting if mounting is None else mounting
        parent = np.swapaxes(kinematics.attach, 1, 2) @ mounting[JOINT_PARENT_IMU]
        to_chip = np.swapaxes(mounting, 1, 2)
        parent_lever = kinematics.imu_position_m[JOINT_PARENT_IMU] - kinematics.joint_origin_m
        parent_lever = (to_chip[JOINT_PARENT_IMU] @ parent_lever[..., None])[..., 0]
        child_lever = (to_chip[JOINT_CHILD_IMU] @ kinematics.imu_position_m[JOINT_CHILD_IMU][..., None])[..., 0]
        return cls(parent, mounting[JOINT_CHILD_IMU].copy(), parent_lever, child_lever)
