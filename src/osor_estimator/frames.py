"""How each joint sees its two IMUs: rotations from the sensor frames into the joint's frames.

For joint j with parent IMU p and child IMU c, ``parent_from_sensor[j]`` maps parent-sensor
vectors into the joint frame at zero angle (``A_j^T M_p``) and ``child_from_sensor[j]`` maps
child-sensor vectors into the child segment frame (``M_c``); the two frames differ by exactly
``rot_y(q_j)``. The lever arms are each IMU's position relative to the joint's hinge, in the chip's
frame, for removing rotation-induced accelerations. Built from ``kinematics.yaml`` (attachments,
positions and IMU mountings), or refined by a calibration (``osor_estimator.calibration``).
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
    parent_lever_m: np.ndarray  # (12, 3) parent IMU from the hinge, parent chip frame
    child_lever_m: np.ndarray  # (12, 3) child IMU from the hinge, child chip frame

    @classmethod
    def from_kinematics(cls, kinematics: HandKinematics, mounting: np.ndarray | None = None) -> JointFrames:
        """Frames from the configured geometry; ``mounting`` (13, 3, 3) overrides the IMU mountings."""
        mounting = kinematics.imu_mounting if mounting is None else mounting
        parent = np.swapaxes(kinematics.attach, 1, 2) @ mounting[JOINT_PARENT_IMU]
        to_chip = np.swapaxes(mounting, 1, 2)
        parent_lever = kinematics.imu_position_m[JOINT_PARENT_IMU] - kinematics.joint_origin_m
        parent_lever = (to_chip[JOINT_PARENT_IMU] @ parent_lever[..., None])[..., 0]
        child_lever = (to_chip[JOINT_CHILD_IMU] @ kinematics.imu_position_m[JOINT_CHILD_IMU][..., None])[..., 0]
        return cls(parent, mounting[JOINT_CHILD_IMU].copy(), parent_lever, child_lever)
