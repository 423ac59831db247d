"""Hinge axes learnt online: chips tilted off their configured mountings, and what stays unknown."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from osor_estimator import EstimatorSettings, HingeFilter, JointFrames
from osor_estimator.axis_tilt import AxisTilts, tilt_and_twist
from osor_estimator.calibration import fit_hinge_axes
from osor_kinematics.rotations import from_yaw_pitch_roll, rot_y
from osor_msgs_py.layout import JOINT_CHILD_IMU, NUM_JOINTS
from osor_sim.scenario import BENCHMARK_IMU, Scenario, ScenarioSettings, hand_reach_rad
from osor_sim.wrist import WristMotionSettings

RATE_HZ = 200.0
MOUNTING_STD_RAD = float(np.deg2rad(3.0))
TOLD = EstimatorSettings(
    accel_noise_m_s2=BENCHMARK_IMU.accel_noise_m_s2, gyro_noise_rad_s=BENCHMARK_IMU.gyro_noise_rad_s
)
LEARNING = dataclasses.replace(TOLD, mounting_std_rad=MOUNTING_STD_RAD)


def _scenario(kinematics, hand_model, seed: int, *, wrist_turning: bool = True, **imu_changes) -> Scenario:
    reach = hand_reach_rad(hand_model)
    start = np.random.default_rng(seed + 1000).uniform(reach[:, 0], reach[:, 1])
    imu = dataclasses.replace(BENCHMARK_IMU, **imu_changes)
    wrist = WristMotionSettings(enabled=wrist_turning)
    return Scenario(ScenarioSettings(seed=seed, rate_hz=RATE_HZ, imu=imu, wrist=wrist), kinematics, reach, start)


def _track(kinematics, hand_model, settings: EstimatorSettings, chunk) -> tuple[HingeFilter, np.ndarray]:
    estimator = HingeFilter(JointFrames.from_kinematics(kinematics), settings, hand_model.rest_angle_rad)
    out = np.empty_like(chunk.angle_rad)
    for k in range(chunk.time_s.size):
        estimator.update(chunk.accel_m_s2[k], chunk.gyro_rad_s[k], chunk.valid[k], chunk.dt_s[k])
        out[k] = estimator.angle_rad
    return estimator, out


def _true_tilts_and_offsets(kinematics, mounting: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What each joint should learn of the chips' true ``mounting`` (13, 3, 3): tilts (12, 4), and
    the angle offsets (12,) the twists about the hinges leave."""
    told, true = JointFrames.from_kinematics(kinematics), JointFrames.from_kinematics(kinematics, mounting)
    parent_tilt, parent_twist = tilt_and_twist(true.parent_from_sensor @ np.swapaxes(told.parent_from_sensor, 1, 2))
    child_tilt, child_twist = tilt_and_twist(true.child_from_sensor @ np.swapaxes(told.child_from_sensor, 1, 2))
    return np.concatenate([parent_tilt, child_tilt], axis=1), child_twist - parent_twist


@pytest.mark.parametrize("wrist_turning", [True, False])
def test_tilted_chips_are_learnt_and_only_the_twists_about_the_hinges_stay_in_the_angles(
    kinematics, hand_model, wrist_turning
):
    """Chips 3 deg (1 sigma per axis) off: with the wrist turning, the tilts are learnt to a fraction
    of a degree within 30 s of motion, and what then remains of the angle error is each joint's
    constant twist offset, which no estimator that reads only the IMUs can remove. On a still
    palm the fingers' own motion shows fewer of the tilts, but it shows the ones that matter
    there: the error beyond the twists is a seventh of what it is without learning."""
    scenario = _scenario(
        kinematics, hand_model, 21, wrist_turning=wrist_turning, mounting_error_std_rad=MOUNTING_STD_RAD
    )
    chunk = scenario.chunk(int(30 * RATE_HZ))
    tilts, offsets = _true_tilts_and_offsets(kinematics, scenario.imus.mounting)
    beyond_twist = {}
    for settings in (TOLD, LEARNING):
        estimator, angle = _track(kinematics, hand_model, settings, chunk)
        error = angle - chunk.angle_rad - offsets
        beyond_twist[settings.mounting_std_rad] = np.rad2deg(np.sqrt(np.mean(error[int(10 * RATE_HZ) :] ** 2)))
    assert 5.0 * beyond_twist[MOUNTING_STD_RAD] < beyond_twist[0.0], beyond_twist
    if not wrist_turning:
        assert beyond_twist[MOUNTING_STD_RAD] < 1.0, beyond_twist
        return
    learnt_off = np.rad2deg(np.abs(estimator.axis_tilt_rad - tilts))
    assert np.median(learnt_off) < 0.3 and learnt_off.max() < 1.5, learnt_off
    assert beyond_twist[MOUNTING_STD_RAD] < 0.7, beyond_twist  # the estimator's RMS target


def test_a_chip_turned_about_its_hinge_offsets_the_angle_and_is_not_taken_for_a_tilt(kinematics, hand_model):
    """A child chip turned 5 deg about its joint's hinge changes nothing the gyros or the
    accelerometers can tell from a joint 5 deg further bent: the angle is 5 deg off, and no tilt
    is learnt from it."""
    joint = 2
    scenario = _scenario(kinematics, hand_model, 22)
    turned = np.deg2rad(5.0)
    child = JOINT_CHILD_IMU[joint]
    # The child segment frame from the chip, turned about the hinge (the segment's y).
    scenario.imus.mounting[child] = rot_y(np.array(turned)) @ scenario.imus.mounting[child]
    chunk = scenario.chunk(int(20 * RATE_HZ))
    estimator, angle = _track(kinematics, hand_model, LEARNING, chunk)
    error = angle[int(10 * RATE_HZ) :, joint] - chunk.angle_rad[int(10 * RATE_HZ) :, joint]
    assert abs(np.mean(error) - turned) < np.deg2rad(0.5)
    assert np.abs(estimator.axis_tilt_rad[joint]).max() < np.deg2rad(0.5)


def test_true_mountings_are_kept(kinematics, hand_model):
    """Learning on a hand whose chips sit where kinematics.yaml says: the tilts stay near zero
    (the chips' gyro biases across the hinges are estimated with them, not taken for tilts) and
    the angles stay within the estimator's targets once the tilts have settled."""
    chunk = _scenario(kinematics, hand_model, 23).chunk(int(30 * RATE_HZ))
    estimator, angle = _track(kinematics, hand_model, LEARNING, chunk)
    assert np.abs(estimator.axis_tilt_rad).max() < np.deg2rad(0.7)
    error = np.rad2deg(angle - chunk.angle_rad)[int(10 * RATE_HZ) :]
    assert np.sqrt(np.mean(error**2)) < 0.7 and np.abs(error).max() < 3.0


@pytest.mark.parametrize("seed", [0, 1])
def test_the_online_tilts_agree_with_the_offline_gauss_newton_fit(seed):
    """The same constraint two ways, on 12 hinges whose chips sit 3 deg off frames that are the
    identity: the extended-Kalman steps of ``AxisTilts`` over a stream, and
    ``calibration.fit_hinge_axes`` over the whole of it, find the same hinge axes, and both find
    the true ones."""
    rng = np.random.default_rng(seed)
    samples, noise_rad_s = 3000, 0.01
    mounting = from_yaw_pitch_roll(rng.normal(0.0, MOUNTING_STD_RAD, (2 * NUM_JOINTS, 3)))  # segment from chip
    parent = rng.normal(0.0, 2.0, (samples, NUM_JOINTS, 3))  # each parent turning every way
    angle = np.cumsum(rng.normal(0.0, 0.05, (samples, NUM_JOINTS)), axis=0)
    child = (np.swapaxes(rot_y(angle), -1, -2) @ parent[..., None])[..., 0]
    child[..., 1] += rng.normal(0.0, 4.0, (samples, NUM_JOINTS))  # each joint's own rate, about y
    segment = np.concatenate([parent, child], axis=1)  # (samples, 24, 3)
    chip = np.einsum("rab,tra->trb", mounting, segment) + rng.normal(0.0, noise_rad_s, segment.shape)
    tilts = AxisTilts(
        np.tile(np.eye(3), (2 * NUM_JOINTS, 1, 1)),
        tilt_std_rad=MOUNTING_STD_RAD,
        gyro_bias_std_rad_s=0.03,
        bias_drift_rad_s_per_sqrt_s=2e-4,
        gyro_noise_rad_s=noise_rad_s,
        gate_sigma=5.0,
    )
    frames = np.tile(np.eye(3), (2 * NUM_JOINTS, 1, 1))
    for rate in chip:
        projected = np.einsum("rab,rb->ra", frames, rate)
        plane_rate, axis_rate = projected[:, 0] - 1j * projected[:, 2], projected[:, 1]
        if tilts.due(0.01) and tilts.learn(plane_rate, axis_rate, np.ones(NUM_JOINTS, bool)):
            frames = tilts.frames()
    frames = tilts.frames()
    online = frames[:, 1, :]  # the hinge axis in each chip's frame
    usable = np.ones(chip.shape[:2], dtype=bool)
    y = np.tile([0.0, 1.0, 0.0], (NUM_JOINTS, 1))
    topology = (np.arange(NUM_JOINTS), np.arange(NUM_JOINTS, 2 * NUM_JOINTS))
    offline = np.concatenate(fit_hinge_axes(chip, usable, y, y, topology)[:2])
    true = mounting[:, 1, :]

    def apart_deg(a, b):
        return np.rad2deg(np.arccos(np.clip(np.einsum("ra,ra->r", a, b), -1.0, 1.0)))

    assert apart_deg(online, offline).max() < 0.02
    assert apart_deg(online, true).max() < 0.1 and apart_deg(offline, true).max() < 0.1
    assert apart_deg(np.concatenate([y, y]), true).min() > 0.1  # the chips were off


def test_a_negative_mounting_prior_is_refused():
    with pytest.raises(ValueError, match="mounting_std_rad"):
        EstimatorSettings(mounting_std_rad=-0.01)
