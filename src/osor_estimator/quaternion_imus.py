"""IMUs that fuse on board and report an orientation quaternion instead of raw samples.

The hinge filter needs, per IMU, a vector common to all segments and the body angular rate. An
on-board fusion's quaternion ``q`` (world from sensor, world z up, its own drifting heading) gives
both: gravity in the sensor frame, ``g R(q)^T e_z``, which no heading drift affects, and the body
rate from consecutive samples, ``log(q_prev* q) / dt``, in which a slow heading drift is a tiny
rate error that the filter's bias state absorbs. A first sample (or one after a gap) has no rate
yet: its gyro part is NaN, which the filter treats as a missing gyro sample.
"""

from __future__ import annotations

import numpy as np

from osor_kinematics import quaternion as quat
from osor_kinematics.hand import STANDARD_GRAVITY_M_S2

#: A wire quaternion whose norm is further than this from 1 is garbage, not rounding.
MAX_NORM_ERROR = 0.05
_WORLD_UP = np.array([0.0, 0.0, 1.0])


class QuaternionImus:
    """Turns the quaternion rows of a frame into (specific force, rate) rows, keeping the last sample."""

    def __init__(self, mask: np.ndarray) -> None:
        self.mask = np.asarray(mask, dtype=bool)
        self._previous = np.full((int(self.mask.sum()), 4), np.nan)

    def convert(self, quaternion: np.ndarray, valid: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(accel m/s^2, gyro rad/s), each (k, 3), for the k quaternion IMUs' samples (k, 4) wxyz.

        Invalid or non-unit samples give NaN (and are not kept as the previous sample)."""
        norm = np.linalg.norm(quaternion, axis=1)
        good = valid & (np.abs(norm - 1.0) < MAX_NORM_ERROR)
        q = quaternion / np.where(good, norm, 1.0)[:, None]
        up = quat.rotate(quat.conjugate(q), _WORLD_UP)  # R^T e_z: where the sensor sees "up"
        accel = np.where(good[:, None], STANDARD_GRAVITY_M_S2 * up, np.nan)
        step = quat.to_rotation_vector(quat.multiply(quat.conjugate(self._previous), q))
        gyro = np.where(good[:, None] & (dt_s > 0.0), step / dt_s if dt_s > 0.0 else np.nan, np.nan)
        self._previous = np.where(good[:, None], q, np.nan)
        return accel, gyro
