"""IMU health on offline scenarios: no false alarm on a healthy hand moving fast under a turning
wrist; each fault found (stopped, garbage flagged valid, frozen, a chip turned on its segment)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from osor_driver.imu_health import ImuHealth
from osor_estimator import JointFrames
from osor_msgs_py.layout import IMU_NAMES, JOINT_CHILD_IMU, JOINT_PARENT_IMU, joint_index
from osor_protocol.messages import TelemetryScale
from osor_sim.scenario import BENCHMARK_IMU, Scenario, ScenarioSettings, hand_reach_rad

BATCH = 5


def _scenario(kinematics, hand_model, seed: int, rate_hz: float, **imu_changes) -> Scenario:
    reach = hand_reach_rad(hand_model)
    start = np.random.default_rng(seed).uniform(reach[:, 0], reach[:, 1])
    imu = dataclasses.replace(BENCHMARK_IMU, **imu_changes)
    return Scenario(ScenarioSettings(seed=seed, rate_hz=rate_hz, imu=imu), kinematics, reach, start)


def _screen(health: ImuHealth, chunk, corrupt=None):
    """Run ``chunk`` through ``health`` in batches, the true angles standing in for the estimate;
    ``corrupt(raw, valid, k)`` may change a batch first. Returns (faulty IMUs, inconsistent joints)
    per batch."""
    scale = TelemetryScale.for_ranges(16, 2000)
    faulty, inconsistent = [], []
    for k in range(0, chunk.time_s.size - BATCH + 1, BATCH):
        window = slice(k, k + BATCH)
        raw = scale.raw_from_si(chunk.accel_m_s2[window], chunk.gyro_rad_s[window])
        valid = chunk.valid[window].copy()
        if corrupt is not None:
            corrupt(raw, valid, k)
        accel, gyro = scale.accel_m_s2(raw), scale.gyro_rad_s(raw)
        accepted = health.screen(raw, accel, gyro, valid, chunk.dt_s[window])
        health.check_hinges(
            accel[-1], gyro[-1], accepted[-1], chunk.angle_rad[k + BATCH - 1], float(chunk.dt_s[window].sum())
        )
        faulty.append(health.faulty.copy())
        inconsistent.append(health.inconsistent.copy())
    return np.array(faulty), np.array(inconsistent)


@pytest.mark.parametrize(("seed", "rate_hz"), [(21, 200.0), (22, 1000.0)])
def test_a_healthy_hand_moving_fast_under_a_turning_wrist_raises_no_alarm(kinematics, hand_model, seed, rate_hz):
    """The estimator benchmark's sensor errors, 3-deg mounting errors, 5 % dropped samples."""
    scenario = _scenario(
        kinematics, hand_model, seed, rate_hz, mounting_error_std_rad=np.deg2rad(3.0), drop_probability=0.05
    )
    chunk = scenario.chunk(int(20 * rate_hz))
    health = ImuHealth(JointFrames.from_kinematics(kinematics))
    faulty, inconsistent = _screen(health, chunk)
    assert not faulty.any() and not inconsistent.any()


@pytest.fixture
def chunk(kinematics, hand_model):
    return _scenario(kinematics, hand_model, 23, 1000.0).chunk(4000)


def _fault_from(k: int) -> bool:
    return k >= 1000  # 1 s into the chunk


def test_a_stopped_imu_is_stale_within_its_timeout_and_recovers(kinematics, chunk):
    imu = IMU_NAMES.index("ring_proximal")

    def stop_for_a_second(raw, valid, k):
        if 1000 <= k < 2000:
            valid[:, imu] = False

    health = ImuHealth(JointFrames.from_kinematics(kinematics))
    faulty, _ = _screen(health, chunk, stop_for_a_second)
    when = np.flatnonzero(faulty[:, imu]) * BATCH
    assert when[0] - 1000 <= 55  # within stale_after_s (50 ms) and a batch
    # Trusted again recover_after_s (0.5 s) after its rejected fraction (a 0.1-s average) fell below half.
    assert 2000 + 500 <= when[-1] + BATCH <= 2000 + 600
    assert not np.delete(faulty, imu, axis=1).any()


def test_garbage_flagged_valid_is_implausible_and_never_accepted(kinematics, chunk):
    imu = IMU_NAMES.index("middle_distal")
    rng = np.random.default_rng(5)

    def garbage(raw, valid, k):
        if _fault_from(k):
            raw[:, imu] = rng.integers(-32768, 32768, (BATCH, 6))

    health = ImuHealth(JointFrames.from_kinematics(kinematics))
    faulty, _ = _screen(health, chunk, garbage)
    assert faulty[1000 // BATCH + 10 :, imu].all()  # within 50 ms, and for good
    assert not np.delete(faulty, imu, axis=1).any()


def test_a_frozen_imu_is_found_and_a_still_one_is_not(kinematics, hand_model, chunk):
    imu = IMU_NAMES.index("thumb_distal")
    frozen_at = {}

    def freeze(raw, valid, k):
        if _fault_from(k):
            frozen_at.setdefault("raw", raw[0, imu].copy())
            raw[:, imu] = frozen_at["raw"]

    health = ImuHealth(JointFrames.from_kinematics(kinematics))
    faulty, _ = _screen(health, chunk, freeze)
    assert faulty[1000 // BATCH + 6 :, imu].all() and not faulty[: 1000 // BATCH, imu].any()
    # A hand held still: its IMUs' noise changes their counts every sample.
    scenario = _scenario(kinematics, hand_model, 24, 1000.0)
    still = scenario.rest_chunk(2000)
    faulty, _ = _screen(ImuHealth(JointFrames.from_kinematics(kinematics)), still)
    assert not faulty.any()


def test_a_chip_turned_on_its_segment_makes_its_joints_inconsistent(kinematics, hand_model):
    """The IMU of the index finger's distal segment turned 40 deg about the segment's long axis (it came
    loose): the hinge checks name the joint within a few seconds of motion (when gravity leans along the turned
    axes) and keep it named, the joints
    the IMU has no part in stay consistent."""
    scenario = _scenario(kinematics, hand_model, 25, 1000.0)
    imu = IMU_NAMES.index("index_distal")
    turn = np.deg2rad(40.0)
    c, s = np.cos(turn), np.sin(turn)
    about_segment_x = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    scenario.imus.mounting[imu] = about_segment_x @ scenario.imus.mounting[imu]
    chunk = scenario.chunk(6000)
    health = ImuHealth(JointFrames.from_kinematics(kinematics))
    _, inconsistent = _screen(health, chunk)
    joint = joint_index("index_distal")
    first = int(np.flatnonzero(inconsistent[:, joint])[0])
    assert first * BATCH < 2500
    assert inconsistent[first:, joint].mean() > 0.95
    unrelated = [j for j in range(12) if imu not in (JOINT_PARENT_IMU[j], JOINT_CHILD_IMU[j])]
    assert not inconsistent[:, unrelated].any()
