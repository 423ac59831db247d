"""Hinge axes and zero offsets fitted from a short motion of a hand whose IMUs sit off their mountings."""

from __future__ import annotations

import numpy as np

from osor_estimator import HingeFilter, JointFrames
from osor_estimator.calibration import calibrate

from .test_estimator import TOLD, _scenario, _track


def _rms_deg(estimator, chunk) -> float:
    error = np.rad2deg(_track(estimator, chunk) - chunk.angle_rad)[200:]
    return float(np.sqrt(np.mean(error**2)))


def test_calibration_recovers_the_mountings_from_a_short_motion(kinematics, hand_model):
    rate = 200.0
    scenario = _scenario(kinematics, hand_model, 11, rate, mounting_error_std_rad=np.deg2rad(3.0))
    start = scenario.chunk(1)  # the pose the hand rests in while the reference is recorded
    rest = scenario.rest_chunk(int(2 * rate))
    motion = scenario.chunk(int(30 * rate))
    gyro, accel = (np.concatenate([rest.__dict__[k], motion.__dict__[k]]) for k in ("gyro_rad_s", "accel_m_s2"))
    valid = np.concatenate([rest.valid, motion.valid])
    reference = np.arange(valid.shape[0]) < rest.valid.shape[0]
    nominal = JointFrames.from_kinematics(kinematics)
    result = calibrate(nominal, gyro, accel, valid, reference=reference, reference_angle_rad=start.angle_rad[-1])

    # Each joint's true frames, from the chips' true mountings.
    true = JointFrames.from_kinematics(kinematics, scenario.imus.mounting)
    for fitted, actual in (
        (result.frames.parent_from_sensor, true.parent_from_sensor),
        (result.frames.child_from_sensor, true.child_from_sensor),
    ):
        axis_error = np.arccos(np.clip(np.sum(fitted[:, 1] * actual[:, 1], axis=1), -1, 1))
        assert np.rad2deg(axis_error).max() < 0.5
    assert np.rad2deg(result.axis_change_rad).max() > 1.0  # there was something to correct
    assert "axes moved" in result.summary()

    check = scenario.chunk(int(20 * rate))
    calibrated = _rms_deg(HingeFilter(result.frames, TOLD, hand_model.rest_angle_rad), check)
    uncalibrated = _rms_deg(HingeFilter(nominal, TOLD, hand_model.rest_angle_rad), check)
    assert calibrated < 0.7 and uncalibrated > 2.0, (calibrated, uncalibrated)


def test_calibration_without_a_reference_is_refused(kinematics):
    nominal = JointFrames.from_kinematics(kinematics)
    samples = np.zeros((10, 13, 3))
    try:
        calibrate(
            nominal,
            samples,
            samples,
            np.ones((10, 13), bool),
            reference=np.zeros(10, bool),
            reference_angle_rad=np.zeros(12),
        )
    except ValueError as error:
        assert "reference" in str(error)
    else:
        raise AssertionError("accepted a calibration without reference samples")
