"""The estimator run again, offline, on a recording's raw IMU topics, against the angles it recorded.

Why: to try estimator settings or fitted joint frames on real data without the hand, and to see how
far the published angles are from what the IMUs alone say. The recorded Imu topics are usually
decimated (``imu_rate_hz``, 50 Hz by default) while the driver fused every telemetry frame (1 kHz),
so some difference is the lower rate's, not the estimator's: the result gives both rates. The
first ``CONVERGE_S`` seconds (the filter finding the angles from its prior) are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_estimator import EstimatorSettings, JointFrames
from osor_estimator.offline import estimate_series
from osor_msgs_py.layout import NUM_JOINTS

from .recorded import RecordedHand

CONVERGE_S = 1.0


@dataclass(frozen=True)
class Reestimation:
    imu_rate_hz: float  # IMU frames per second in the recording
    joint_state_rate_hz: float
    frames_compared: int
    time_s: np.ndarray  # (T,) IMU frames, s from the first
    angle_rad: np.ndarray  # (T, 12) offline estimate
    recorded_rad: np.ndarray  # (T, 12) recorded angles at the IMU frames' stamps
    rms_rad: np.ndarray  # (12,) offline minus recorded, after CONVERGE_S
    max_abs_rad: np.ndarray  # (12,)


def reestimate(hand: RecordedHand, frames: JointFrames, settings: EstimatorSettings) -> Reestimation | None:
    """None when the recording has no IMU frames or no joint states to compare with."""
    imu = hand.imu
    if imu is None or imu.stamp_ns.size < 3 or len(hand.angle_rad) < 2:
        return None
    angle = estimate_series(
        imu.stamp_ns, imu.accel_m_s2, imu.gyro_rad_s, imu.valid, frames=frames, settings=settings
    ).angle_rad
    recorded = np.empty_like(angle)
    stamps = hand.angle_stamp_ns.astype(np.float64)
    for j in range(NUM_JOINTS):
        recorded[:, j] = np.interp(imu.stamp_ns, stamps, hand.angle_rad.values[:, j], left=np.nan, right=np.nan)
    time_s = imu.time_s
    compared = (time_s >= CONVERGE_S) & np.isfinite(recorded).all(axis=1)
    difference = angle[compared] - recorded[compared]
    span_imu = time_s[-1] if time_s[-1] > 0 else np.nan
    span_joints = (hand.angle_stamp_ns[-1] - hand.angle_stamp_ns[0]) * 1e-9
    return Reestimation(
        imu_rate_hz=float((imu.stamp_ns.size - 1) / span_imu),
        joint_state_rate_hz=float((len(hand.angle_rad) - 1) / span_joints) if span_joints > 0 else float("nan"),
        frames_compared=int(np.count_nonzero(compared)),
        time_s=time_s,
        angle_rad=angle,
        recorded_rad=recorded,
        rms_rad=np.sqrt(np.mean(difference**2, axis=0)) if difference.size else np.full(NUM_JOINTS, np.nan),
        max_abs_rad=np.max(np.abs(difference), axis=0) if difference.size else np.full(NUM_JOINTS, np.nan),
    )
