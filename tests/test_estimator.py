"""Joint angles from IMUs: accuracy on the simulated hand, continuity, and robustness to bad samples."""

import numpy as np
import pytest

from osor_driver.estimator import EstimatorSettings, JointAngleEstimator
from osor_kinematics.hand import GRAVITY_WORLD_M_S2
from osor_msgs_py.layout import NUM_IMUS, joint_index

DT = 1e-3


def _ideal_imus(kinematics, q, rate):
    world = kinematics.segment_orientations(q)
    accel = np.einsum("nji,j->ni", world, -GRAVITY_WORLD_M_S2)
    return accel, kinematics.segment_angular_velocities(q, rate)


def test_tracks_the_simulated_hand_through_random_gestures(firmware, kinematics, rng):
    estimator = JointAngleEstimator(kinematics)
    firmware.session_active = True
    errors = []
    for tick in range(5000):
        if tick % 1000 == 0:
            firmware.setpoint_pa = rng.uniform(-50e3, 140e3, 12)
        firmware.tick(tick * DT, DT)
        accel, gyro = firmware.plant.imu_samples()
        estimator.update(accel, gyro, np.ones(NUM_IMUS, bool), DT)
        errors.append(estimator.angle_rad - firmware.plant.angle_rad)
    error_deg = np.rad2deg(np.abs(np.array(errors[200:])))
    assert error_deg.max() < 1.0
    assert np.sqrt(np.mean(error_deg**2)) < 0.3


def test_angle_is_continuous_beyond_180_degrees(kinematics):
    estimator = JointAngleEstimator(kinematics)
    j = joint_index("index_distal")
    rate = np.zeros(12)
    rate[j] = 2.0  # rad/s, sweeping 0 -> 4 rad (229 deg)
    for tick in range(2001):
        q = rate * tick * DT
        accel, gyro = _ideal_imus(kinematics, q, rate)
        estimator.update(accel, gyro, np.ones(NUM_IMUS, bool), DT)
    assert estimator.angle_rad[j] == pytest.approx(4.0, abs=1e-3)
    assert estimator.velocity_rad_s[j] == pytest.approx(2.0, abs=1e-9)


def test_invalid_and_non_finite_samples_leave_the_state_untouched(kinematics):
    estimator = JointAngleEstimator(kinematics)
    q = np.full(12, 0.7)
    accel, gyro = _ideal_imus(kinematics, q, np.zeros(12))
    estimator.update(accel, gyro, np.ones(NUM_IMUS, bool), DT)
    np.testing.assert_allclose(estimator.angle_rad, q, atol=1e-9)
    bad_accel, bad_gyro = accel.copy(), gyro.copy()
    bad_accel[5] = np.nan
    bad_gyro[7] = np.inf
    valid = np.ones(NUM_IMUS, bool)
    valid[9] = False
    bad_accel[9] = 1e6
    for _ in range(100):
        estimator.update(bad_accel, bad_gyro, valid, DT)
    assert np.all(np.isfinite(estimator.angle_rad))
    np.testing.assert_allclose(estimator.angle_rad, q, atol=1e-9)


def test_gravity_corrects_gyro_drift(kinematics):
    estimator = JointAngleEstimator(kinematics, EstimatorSettings(correction_gain_per_s=2.0))
    q = np.full(12, 0.5)
    accel, gyro = _ideal_imus(kinematics, q, np.zeros(12))
    biased = gyro + 0.01  # rad/s on every axis of every IMU
    for _ in range(5000):
        estimator.update(accel, biased, np.ones(NUM_IMUS, bool), DT)
    # Steady offset of a complementary filter: bias / gain, well under a degree here.
    assert np.abs(estimator.angle_rad - q).max() < 0.011


def test_without_gravity_correction_the_gyro_alone_drifts(kinematics):
    estimator = JointAngleEstimator(kinematics, EstimatorSettings(correction_gain_per_s=0.0))
    q = np.full(12, 0.5)
    accel, gyro = _ideal_imus(kinematics, q, np.zeros(12))
    for _ in range(1000):
        estimator.update(accel, gyro + 0.01, np.ones(NUM_IMUS, bool), DT)
    assert np.abs(estimator.angle_rad - q).max() > 0.005
