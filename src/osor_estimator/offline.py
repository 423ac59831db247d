"""The hinge filter over a whole recorded series: for ``osor estimate``, re-estimation in the analysis,
and anything else that has the raw IMU samples but not the hand.

A recursive filter runs one frame after the other, so this is a loop over frames; each step is the
driver's vectorised update of all 12 joints. The frames' own stamps give the time steps: a missing
frame is a longer step, a repeated stamp no step at all (the filter ignores it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_msgs_py.layout import NUM_JOINTS

from .frames import JointFrames
from .hinge_filter import EstimatorSettings, HingeFilter


@dataclass(frozen=True)
class OfflineEstimate:
    angle_rad: np.ndarray  # (T, 12) after each frame
    velocity_rad_s: np.ndarray  # (T, 12)
    angle_std_rad: np.ndarray  # (T, 12) the filter's own 1 sigma


def estimate_series(
    stamp_ns: np.ndarray,
    accel_m_s2: np.ndarray,
    gyro_rad_s: np.ndarray,
    valid: np.ndarray,
    *,
    frames: JointFrames,
    settings: EstimatorSettings | None = None,
    initial_angle_rad: np.ndarray | None = None,
) -> OfflineEstimate:
    """Joint angles from T frames of the 13 IMUs: ``stamp_ns`` (T,) ascending, accelerations and
    rates (T, 13, 3) in the sensor frames, ``valid`` (T, 13) false where an IMU's sample is missing.

    The first frame's step is the median frame interval (it has no predecessor)."""
    count = stamp_ns.size
    out = OfflineEstimate(*(np.empty((count, NUM_JOINTS)) for _ in range(3)))
    if count == 0:
        return out
    steps_s = np.diff(stamp_ns.astype(np.int64)) * 1e-9
    positive = steps_s[steps_s > 0.0]
    first_s = float(np.median(positive)) if positive.size else 1e-3
    dt_s = np.concatenate([[first_s], steps_s])
    estimator = HingeFilter(frames, settings or EstimatorSettings(), initial_angle_rad)
    for k in range(count):
        estimator.update(accel_m_s2[k], gyro_rad_s[k], valid[k], float(dt_s[k]))
        out.angle_rad[k] = estimator.angle_rad
        out.velocity_rad_s[k] = estimator.velocity_rad_s
        out.angle_std_rad[k] = estimator.angle_std_rad
    return out
