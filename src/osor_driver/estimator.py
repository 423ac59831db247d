"""Joint angles from the 13 IMUs: a hinge-aware complementary filter, vectorised over the 12 joints.

Each joint is one rotational DOF about a known hinge axis, so its angle is observable directly:

* **Gyro path.** The joint rate is the child's angular rate minus the parent's, on the hinge axis:
  ``rate = w_child[y] - (A^T w_parent)[y]`` (A: the joint's attachment rotation). Integrated, it
  tracks fast pneumatic motion.
* **Gravity path.** With ``u`` the specific force each IMU measures (gravity when not accelerating),
  ``angle = psi(A^T u_parent) - psi(u_child)`` where ``psi(v) = atan2(-v_z, v_x)`` is the direction
  of ``v`` in the hinge plane. It is drift free but noisy and undefined when the hinge is vertical.
* The gravity angle pulls the integrated angle with gain ``correction_gain_per_s``, weighted off
  when the hinge plane sees too little gravity or an IMU reads far from 1 g (acceleration). The
  innovation is wrapped to (-pi, pi] so the estimate is continuous beyond +-180 deg.
* A sample flagged invalid or holding NaN/inf contributes nothing: the joints it touches hold their
  last estimate until the IMU recovers.

Issue 4 replaces this with the full estimator (online gyro bias, calibration); the interface stays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_kinematics import HandKinematics
from osor_kinematics.hand import GRAVITY_WORLD_M_S2
from osor_msgs_py.layout import JOINT_CHILD_IMU, JOINT_PARENT_IMU, NUM_JOINTS

_GRAVITY_M_S2 = float(np.linalg.norm(GRAVITY_WORLD_M_S2))


@dataclass(frozen=True)
class EstimatorSettings:
    """Settings of the joint-angle estimator (see the README's table)."""

    correction_gain_per_s: float = 2.0  # 1/s: how fast gravity corrects gyro drift; 0 = gyro only
    accel_rejection_m_s2: float = 2.0  # skip gravity correction if | |a| - g | exceeds this
    min_gravity_visibility: float = 0.25  # fraction of g that must lie in the hinge plane


def _hinge_plane_angle(v: np.ndarray) -> np.ndarray:
    return np.arctan2(-v[..., 2], v[..., 0])


def _wrap(angle_rad: np.ndarray) -> np.ndarray:
    return np.pi - np.mod(np.pi - angle_rad, 2.0 * np.pi)


class JointAngleEstimator:
    """State: the 12 angles, their rates and which joints have been initialised from gravity."""

    def __init__(self, kinematics: HandKinematics, settings: EstimatorSettings = EstimatorSettings()) -> None:
        self.settings = settings
        self._attach_t = np.swapaxes(kinematics.attach, 1, 2)  # joint frame from parent frame
        self.angle_rad = np.zeros(NUM_JOINTS)
        self.velocity_rad_s = np.zeros(NUM_JOINTS)
        self.initialised = np.zeros(NUM_JOINTS, dtype=bool)
        self.gravity_weight = np.zeros(NUM_JOINTS)  # last correction weight per joint, observable

    def update(self, accel_m_s2: np.ndarray, gyro_rad_s: np.ndarray, imu_valid: np.ndarray, dt_s: float) -> None:
        """Fuse one sample of all 13 IMUs taken ``dt_s`` after the previous one."""
        s = self.settings
        imu_valid = imu_valid & np.isfinite(accel_m_s2).all(axis=1) & np.isfinite(gyro_rad_s).all(axis=1)
        accel_m_s2 = np.where(imu_valid[:, None], accel_m_s2, 0.0)
        gyro_rad_s = np.where(imu_valid[:, None], gyro_rad_s, 0.0)
        parent_up = np.einsum("jab,jb->ja", self._attach_t, accel_m_s2[JOINT_PARENT_IMU])
        child_up = accel_m_s2[JOINT_CHILD_IMU]
        both_valid = imu_valid[JOINT_PARENT_IMU] & imu_valid[JOINT_CHILD_IMU]

        parent_rate = np.einsum("jb,jb->j", self._attach_t[:, 1, :], gyro_rad_s[JOINT_PARENT_IMU])
        rate = gyro_rad_s[JOINT_CHILD_IMU, 1] - parent_rate
        rate = np.where(both_valid, rate, 0.0)

        gravity_angle = _hinge_plane_angle(parent_up) - _hinge_plane_angle(child_up)
        visibility = np.minimum(np.hypot(parent_up[:, 0], parent_up[:, 2]), np.hypot(child_up[:, 0], child_up[:, 2]))
        quiet = np.abs(np.linalg.norm(accel_m_s2, axis=1) - _GRAVITY_M_S2) < s.accel_rejection_m_s2
        usable = both_valid & quiet[JOINT_PARENT_IMU] & quiet[JOINT_CHILD_IMU]
        usable &= visibility > s.min_gravity_visibility * _GRAVITY_M_S2

        fresh = usable & ~self.initialised
        # A joint starts on the branch (-pi, pi]; from then on it is tracked continuously.
        self.angle_rad = np.where(fresh, _wrap(gravity_angle), self.angle_rad + rate * dt_s)
        self.initialised |= fresh
        weight = np.where(usable & ~fresh, min(1.0, s.correction_gain_per_s * dt_s), 0.0)
        # Unwrapped: the innovation is wrapped, never the angle itself.
        self.angle_rad = self.angle_rad + weight * _wrap(gravity_angle - self.angle_rad)
        self.velocity_rad_s = rate
        self.gravity_weight = weight
