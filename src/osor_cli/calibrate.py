"""``osor calibrate``: fit every joint's hinge axes and zero offsets to a recorded motion.

Record with the IMU topics at a useful rate (``imu_rate_hz`` 100 or more), the hand vented and still
for the first ``--rest-seconds`` (the reference: the printed rest angles of the AOB model), then
moved through its range with the wrist turning. The fitted frames go to ``--output``; point the
driver's ``joint_frames_file`` parameter at it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from osor_actuator import load_hand_model
from osor_estimator import JointFrames
from osor_estimator.calibration import calibrate
from osor_estimator.frames_file import save_joint_frames
from osor_kinematics import load_hand_kinematics
from osor_record.imu_series import read_imu_series
from osor_record.summary import RecordingReadError

#: Fewer motion samples than this cannot constrain 12 axis pairs.
MIN_MOTION_SAMPLES = 200


def run_calibrate(recording: Path, output: Path, rest_seconds: float, namespace: str) -> int:
    try:
        series = read_imu_series(recording, namespace)
    except RecordingReadError as error:
        print(f"osor calibrate: {error}", file=sys.stderr)
        return 1
    reference = series.time_s < rest_seconds
    if not reference.any() or np.count_nonzero(~reference) < MIN_MOTION_SAMPLES:
        print(
            f"osor calibrate: {recording} has {series.time_s.size} IMU frames; need a rest span of "
            f"{rest_seconds} s and at least {MIN_MOTION_SAMPLES} frames of motion after it",
            file=sys.stderr,
        )
        return 1
    nominal = JointFrames.from_kinematics(load_hand_kinematics())
    result = calibrate(
        nominal,
        series.gyro_rad_s,
        series.accel_m_s2,
        series.valid,
        reference=reference,
        reference_angle_rad=load_hand_model().rest_angle_rad,
    )
    save_joint_frames(result.frames, output, f"from {recording.name} ({series.time_s.size} frames): {result.summary()}")
    print(f"{result.summary()}\nwrote {output}")
    return 0
