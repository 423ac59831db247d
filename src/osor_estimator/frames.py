"""How each joint sees its two IMUs: rotations from the sensor frames into the joint's frames.

For joint j with parent IMU p and child IMU c, ``parent_from_sensor[j]`` maps parent-sensor
vectors into the joint frame at zero angle (``A_j^T M_p``) and ``child_from_sensor[j]`` maps
child-sensor vectors into the child segment frame (``M_c``); the two frames differ by exactly
``rot_y(q_j)``. Built from ``kinematics.yaml`` (attachments and IMU mountings), or refined by a
calibration (``osor_estimator.calibration``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_kinematics import HandKinematics
from osor_msgs_py.layout import JOINT_CHILD_IMU, JOINT_PARENT_IMU


@dataclass(frozen=True)
class JointFrames:
    parent_from_sensor: np.ndarray  # (12, 3, 3)
    child_from_sensor: np.ndarray  # (12, 3, 3)

    @classmethod
    def from_kinematics(cls, kinematics: HandKinematics, mounting: np.ndarray | None = None) -> JointFrames:
        """Frames from the configured geometry; ``mounting`` (13, 3, 3) overrides the IMU mountings."""
        mounting = kinematics.imu_mounting if mounting is None else mounting
        parent = np.swapaxes(kinematics.attach, 1, 2) @ mounting[JOINT_PARENT_IMU]
        return cls(parent, mounting[JOINT_CHILD_IMU].copy())
