"""Hinge axes and zero offsets fitted from a short motion of a hand whose IMUs sit off their mountings."""

from __future__ import annotations

import dataclasses

import numpy as np

from osor_estimator import HingeFilter, JointFrames
from osor_estimator.calibration import calibrate
from osor_msgs_py.layout import IMU_NAMES
from osor_sim.scenario import BENCHMARK_IMU, Scenario, ScenarioSettings, hand_reach_rad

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
        # The opposable thumb's hinge leans 50 deg out of the palm: the motion turns it least.
        assert np.rad2deg(axis_error).max() < 1.0
        assert np.median(np.rad2deg(axis_error)) < 0.3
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


def test_osor_calibrate_fits_a_recording_and_the_driver_can_load_the_result(kinematics, hand_model, tmp_path):
    """A recorded motion (Imu topics at 100 Hz in an MCAP file, as the recorder writes them) in,
    a joint-frames file out that load_joint_frames accepts and that matches the true mountings."""
    from rclpy.serialization import serialize_message

    from osor_cli.main import main
    from osor_estimator.frames_file import load_joint_frames
    from osor_msgs_py.convert import imu_msg
    from osor_msgs_py.layout import IMU_NAMES
    from osor_msgs_py.names import imu_topic, qualified
    from osor_record.writer import QosSpec, Ros2McapWriter

    rate = 100.0
    imu = dataclasses.replace(BENCHMARK_IMU, mounting_error_std_rad=np.deg2rad(3.0))
    # The recording starts with the vented hand resting at its (nominal) printed rest angles.
    reach, rest = hand_reach_rad(hand_model), hand_model.rest_angle_rad
    scenario = Scenario(ScenarioSettings(seed=14, rate_hz=rate, imu=imu), kinematics, reach, rest)
    chunks = [scenario.rest_chunk(int(2.5 * rate)), scenario.chunk(int(30 * rate))]
    recording = tmp_path / "calibration.mcap"
    writer = Ros2McapWriter(recording)
    for name in IMU_NAMES:
        writer.add_topic(qualified(imu_topic(name)), "sensor_msgs/msg/Imu", [QosSpec()])
    stamp_ns = 1_000_000_000
    for chunk in chunks:
        for k in range(chunk.time_s.size):
            stamp_ns += round(chunk.dt_s[k] * 1e9)
            for i, name in enumerate(IMU_NAMES):
                msg = imu_msg(stamp_ns, name, chunk.accel_m_s2[k, i], chunk.gyro_rad_s[k, i])
                writer.write(qualified(imu_topic(name)), serialize_message(msg), stamp_ns)
    writer.close()

    output = tmp_path / "joint_frames.yaml"
    assert main(["calibrate", str(recording), "--output", str(output)]) == 0
    frames = load_joint_frames(output, kinematics)
    true = JointFrames.from_kinematics(kinematics, scenario.imus.mounting)
    axis_error = np.arccos(
        np.clip(np.sum(frames.child_from_sensor[:, 1] * true.child_from_sensor[:, 1], axis=1), -1, 1)
    )
    assert np.rad2deg(axis_error).max() < 0.5
    check = scenario.chunk(int(20 * rate))
    assert _rms_deg(HingeFilter(frames, TOLD, hand_model.rest_angle_rad), check) < 0.7


def test_a_damaged_frames_file_is_refused_with_the_key(kinematics, tmp_path):
    import pytest

    from osor_config import ConfigError
    from osor_estimator.frames_file import load_joint_frames, save_joint_frames

    nominal = JointFrames.from_kinematics(kinematics)
    path = tmp_path / "frames.yaml"
    save_joint_frames(nominal, path, "round trip")
    text = path.read_text()
    loaded = load_joint_frames(path, kinematics)
    np.testing.assert_allclose(loaded.child_from_sensor, nominal.child_from_sensor, atol=1e-6)
    for damaged, message in (
        (text.replace("thumb_distal:", "thumb_tip:"), "thumb_distal"),
        ("joints: [1, 2", "not valid YAML"),
        (text.replace("child_imu: thumb_distal", "child_imu: thumb_tip"), "joints.thumb_distal.child_imu: unknown IMU"),
        (text.replace("child_imu: thumb_distal", "child_imu: thumb_proximal"), "also the joint's parent_imu"),
        (text.replace("child_imu: thumb_distal", "child_imu: thumb_distal\n    child_lever_mm: 3"), "child_lever_mm"),
    ):
        path.write_text(damaged)
        with pytest.raises(ConfigError, match=message):
            load_joint_frames(path, kinematics)


def test_a_hand_wired_to_other_slots_reads_them_through_its_frames_file(kinematics, hand_model, tmp_path):
    """The same motion with the IMUs' telemetry slots shuffled, read through a frames file that
    names the slots: the same angles, sample for sample; a file without slots keeps the layout's."""
    from osor_estimator.frames_file import load_joint_frames, save_joint_frames

    chunk = _scenario(kinematics, hand_model, 8, 200.0).chunk(400)
    frames = JointFrames.from_kinematics(kinematics)
    slot_of = np.random.default_rng(3).permutation(len(IMU_NAMES))  # IMU i arrives in slot slot_of[i]
    shuffled = dataclasses.replace(
        chunk,
        accel_m_s2=chunk.accel_m_s2[:, np.argsort(slot_of)],
        gyro_rad_s=chunk.gyro_rad_s[:, np.argsort(slot_of)],
        valid=chunk.valid[:, np.argsort(slot_of)],
    )
    path = tmp_path / "rewired.yaml"
    save_joint_frames(frames.rewired(slot_of[frames.parent_imu], slot_of[frames.child_imu]), path, "rewired")
    rewired = load_joint_frames(path, kinematics)
    expected = _track(HingeFilter(frames, TOLD, hand_model.rest_angle_rad), chunk)
    # The file keeps rotation vectors to 1e-6 degrees.
    read = _track(HingeFilter(rewired, TOLD, hand_model.rest_angle_rad), shuffled)
    np.testing.assert_allclose(read, expected, atol=1e-6)
    misread = _track(HingeFilter(frames, TOLD, hand_model.rest_angle_rad), shuffled)
    assert np.nanmax(np.abs(misread - expected)) > 0.1
    path.write_text("\n".join(line for line in path.read_text().splitlines() if "_imu:" not in line))
    np.testing.assert_array_equal(load_joint_frames(path, kinematics).parent_imu, frames.parent_imu)
