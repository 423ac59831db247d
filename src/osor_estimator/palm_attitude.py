"""Fused orientations of all 13 IMUs: the palm base's attitude, then the estimated joint angles.

The joint angles need no absolute orientation; a user who wants one (to draw the hand, to know which
way is up) gets it from one attitude filter on the palm base IMU — a Mahony complementary filter
(gyro integration, gravity correcting the tilt, an integral term for the tilt-axis gyro bias) — and
forward kinematics of the estimated joint angles for the other 12 segments. Without a magnetometer
the heading (rotation about gravity) is relative to the start and drifts with the palm gyro's bias.
"""

from __future__ import annotations

import numpy as np

from osor_kinematics import HandKinematics
from osor_kinematics import quaternion as quat
from osor_kinematics.hand import STANDARD_GRAVITY_M_S2
from osor_kinematics.rotations import rotation_between

#: No gravity correction while the palm IMU reads further than this from 1 g (m/s^2).
_ACCEL_REJECTION_M_S2 = 2.0


class PalmAttitude:
    """World-from-sensor orientation of the palm base IMU (world z up, heading relative)."""

    def __init__(self, kinematics: HandKinematics, gain_per_s: float = 1.0, bias_gain_per_s2: float = 0.05) -> None:
        self.kinematics = kinematics
        self.gain_per_s, self.bias_gain_per_s2 = gain_per_s, bias_gain_per_s2
        self.quaternion = np.array([1.0, 0.0, 0.0, 0.0])
        self.gyro_bias_rad_s = np.zeros(3)
        self._aligned = False

    def update(self, accel_m_s2: np.ndarray, gyro_rad_s: np.ndarray, valid: bool, dt_s: float) -> None:
        """One sample of the palm base IMU (sensor frame)."""
        if not (valid and dt_s > 0.0 and np.isfinite(dt_s) and np.isfinite(accel_m_s2).all()):
            return
        if not np.isfinite(gyro_rad_s).all():
            return
        norm = float(np.linalg.norm(accel_m_s2))
        if not self._aligned:  # start level with gravity: the tilt is known at once
            if norm > 0.5 * STANDARD_GRAVITY_M_S2:
                # R^T e_z = up, i.e. R takes the measured up onto the world's z.
                self.quaternion = quat.from_matrix(rotation_between(accel_m_s2 / norm, np.array([0.0, 0.0, 1.0])))
                self._aligned = True
            return
        rate = gyro_rad_s - self.gyro_bias_rad_s
        if abs(norm - STANDARD_GRAVITY_M_S2) < _ACCEL_REJECTION_M_S2:
            predicted_up = quat.rotate(quat.conjugate(self.quaternion), np.array([0.0, 0.0, 1.0]))
            error = np.cross(accel_m_s2 / norm, predicted_up)
            rate = rate + self.gain_per_s * error
            self.gyro_bias_rad_s = self.gyro_bias_rad_s - self.bias_gain_per_s2 * error * dt_s
        self.quaternion = quat.normalize(quat.multiply(self.quaternion, quat.from_rotation_vector(rate * dt_s)))

    def sensor_orientations(self, angle_rad: np.ndarray, palm_quaternion: np.ndarray | None = None) -> np.ndarray:
        """World-from-sensor quaternions (13, 4) of every IMU, from the palm's attitude (this one's
        now, or ``palm_quaternion``) and the joint angles."""
        k = self.kinematics
        palm = self.quaternion if palm_quaternion is None else palm_quaternion
        palm_segment = quat.to_matrix(palm) @ k.imu_mounting[0].T
        world = k.segment_orientations(angle_rad, palm_segment)
        return quat.from_matrix(world @ k.imu_mounting)
