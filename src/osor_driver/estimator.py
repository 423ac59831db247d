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
        sample = np.concatenate((accel_m_s2, gyro_rad_s), axis=1)  # (13, 6)
        imu_valid = imu_valid & np.isfinite(sample).all(axis=1)
        if not imu_valid.all():
            sample = np.where(imu_valid[:, None], sample, 0.0)
        # Parent accel and gyro in each joint's frame, in one product: (12, 2, 3).
        parent = np.einsum("jab,jkb->jka", self._attach_t, sample[JOINT_PARENT_IMU].reshape(-1, 2, 3))
        child = sample[JOINT_CHILD_IMU]
        both_valid = imu_valid[JOINT_PARENT_IMU] & imu_valid[JOINT_CHILD_IMU]
        rate = np.where(both_valid, child[:, 4] - parent[:, 1, 1], 0.0)

        up_p, up_c = parent[:, 0], child[:, :3]
        gravity_angle = np.arctan2(-up_p[:, 2], up_p[:, 0]) - np.arctan2(-up_c[:, 2], up_c[:, 0])
        visibility = np.minimum(np.hypot(up_p[:, 0], up_p[:, 2]), np.hypot(up_c[:, 0], up_c[:, 2]))
        quiet = np.abs(np.sqrt(np.einsum("ij,ij->i", sample[:, :3], sample[:, :3])) - _GRAVITY_M_S2)
        quiet = quiet < s.accel_rejection_m_s2
        usable = both_valid & quiet[JOINT_PARENT_IMU] & quiet[JOINT_CHILD_IMU]
        usable &= visibility > s.min_gravity_visibility * _GRAVITY_M_S2

        predicted = self.angle_rad + rate * dt_s
        fresh = usable & ~self.initialised
        if fresh.any():
            # A joint starts on the branch (-pi, pi]; from then on it is tracked continuously.
            predicted = np.where(fresh, _wrap(gravity_angle), predicted)
            self.initialised |= fresh
        weight = (usable & ~fresh) * min(1.0, s.correction_gain_per_s * dt_s)
        # Unwrapped: the innovation is wrapped, never the angle itself.
        self.angle_rad = predicted + weight * _wrap(gravity_angle - predicted)
        self.velocity_rad_s = rate
        self.gravity_weight = weight
