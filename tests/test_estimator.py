"""The hinge filter on simulated IMUs: accuracy in motion, bad samples, continuity, long-run stability."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from osor_estimator import EstimatorSettings, HingeFilter, JointFrames
from osor_kinematics.hand import GRAVITY_WORLD_M_S2
from osor_kinematics.rotations import rot_y
from osor_msgs_py.layout import IMU_NAMES, JOINT_CHILD_IMU, JOINT_PARENT_IMU, NUM_IMUS, joint_index
from osor_sim.scenario import BENCHMARK_IMU, Scenario, ScenarioSettings, hand_reach_rad

#: The scenario's sensor specification, as a user would configure it.
TOLD = EstimatorSettings(
    accel_noise_m_s2=BENCHMARK_IMU.accel_noise_m_s2, gyro_noise_rad_s=BENCHMARK_IMU.gyro_noise_rad_s
)


def _scenario(kinematics, hand_model, seed: int, rate_hz: float, **imu_changes) -> Scenario:
    reach = hand_reach_rad(hand_model)
    start = np.random.default_rng(seed + 1000).uniform(reach[:, 0], reach[:, 1])
    imu = dataclasses.replace(BENCHMARK_IMU, **imu_changes)
    return Scenario(ScenarioSettings(seed=seed, rate_hz=rate_hz, imu=imu), kinematics, reach, start)


def _track(estimator: HingeFilter, chunk) -> np.ndarray:
    out = np.empty_like(chunk.angle_rad)
    for k in range(chunk.time_s.size):
        estimator.update(chunk.accel_m_s2[k], chunk.gyro_rad_s[k], chunk.valid[k], chunk.dt_s[k])
        out[k] = estimator.angle_rad
    return out


def _new_filter(kinematics, hand_model, settings: EstimatorSettings = TOLD) -> HingeFilter:
    return HingeFilter(JointFrames.from_kinematics(kinematics), settings, hand_model.rest_angle_rad)


@pytest.mark.parametrize(("seed", "gyro_bias_deg_s"), [(4, 0.5), (5, 0.5), (6, 2.0)])
def test_tracks_fast_motion_and_a_turning_wrist_within_the_targets(kinematics, hand_model, seed, gyro_bias_deg_s):
    """The estimator's targets (0.7 deg RMS, 3 deg max) with no rest calibration, after 1 s to
    converge, up to the noise sweep's largest gyro bias."""
    rate = 200.0
    scenario = _scenario(kinematics, hand_model, seed, rate, gyro_bias_std_rad_s=np.deg2rad(gyro_bias_deg_s))
    chunk = scenario.chunk(int(20 * rate))
    error = np.rad2deg(_track(_new_filter(kinematics, hand_model), chunk) - chunk.angle_rad)[int(rate) :]
    assert np.sqrt(np.mean(error**2)) < 0.7
    assert np.abs(error).max() < 3.0


#: A noisy MEMS gyro (0.1 deg/s/sqrt(Hz), about 3 deg/s per sample at 1 kHz), seeds the filter was never tuned on.
NOISY_GYRO_DEG_S_SQRT_HZ = 0.1


@pytest.mark.parametrize(("rate", "dropped"), [(1000.0, 0.0), (200.0, 0.1)])
def test_a_noisy_gyro_at_the_full_rate_and_dropped_samples_stay_within_the_targets(
    kinematics, hand_model, rate, dropped
):
    """The lever-arm term's angular acceleration differentiates the gyro: told its noise, the
    filter is as accurate at 1 kHz as at 200 Hz (0.7 deg RMS, 3 deg max); with 10 % of the
    samples lost, 1 deg RMS and 4 deg max."""
    gyro_noise_rad_s = np.deg2rad(NOISY_GYRO_DEG_S_SQRT_HZ) * np.sqrt(rate)
    settings = dataclasses.replace(TOLD, gyro_noise_rad_s=gyro_noise_rad_s)
    for seed in (11, 12):
        scenario = _scenario(
            kinematics, hand_model, seed, rate, gyro_noise_rad_s=gyro_noise_rad_s, drop_probability=dropped
        )
        chunk = scenario.chunk(int(10 * rate))
        error = np.rad2deg(_track(_new_filter(kinematics, hand_model, settings), chunk) - chunk.angle_rad)[int(rate) :]
        rms_deg, max_deg = float(np.sqrt(np.mean(error**2))), float(np.abs(error).max())
        assert rms_deg < (1.0 if dropped else 0.7) and max_deg < (4.0 if dropped else 3.0), (seed, rms_deg, max_deg)


def _track_in_batches(estimator: HingeFilter, chunk, size: int) -> np.ndarray:
    """The estimate after each batch of ``size`` samples (the driver's way: one batch per output)."""
    out = []
    for k in range(0, chunk.time_s.size, size):
        batch = slice(k, k + size)
        estimator.update_batch(chunk.accel_m_s2[batch], chunk.gyro_rad_s[batch], chunk.valid[batch], chunk.dt_s[batch])
        out.append(estimator.angle_rad)
    return np.array(out)


@pytest.mark.parametrize("every", [1, 2, 5])
def test_a_batch_of_gravity_every_samples_equals_as_many_single_updates(kinematics, hand_model, every):
    """The closed-form prediction and the once-per-batch measurement are the sequential filter."""
    chunk = _scenario(kinematics, hand_model, 8, 1000.0).chunk(3000)
    settings = dataclasses.replace(TOLD, gravity_every=every)
    single, batched = _new_filter(kinematics, hand_model, settings), _new_filter(kinematics, hand_model, settings)
    expected = _track(single, chunk)[every - 1 :: every]
    np.testing.assert_allclose(_track_in_batches(batched, chunk, every), expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(batched.angle_std_rad, single.angle_std_rad, rtol=1e-9)
    np.testing.assert_allclose(batched.bias_rad_s, single.bias_rad_s, rtol=0, atol=1e-12)


def test_a_held_back_measurement_is_fused_later_exactly_and_dropped_if_never_fused(kinematics, hand_model):
    """predict_batch + measure_pending is update_batch (the driver publishes in between); the
    prediction is the state before the measurement; a measurement left pending is not fused into a
    later step, where it would be stale."""
    chunk = _scenario(kinematics, hand_model, 9, 1000.0).chunk(500)
    whole, halves = _new_filter(kinematics, hand_model), _new_filter(kinematics, hand_model)
    moved = []
    for k in range(0, 500, 5):
        rows = slice(k, k + 5)
        batch = (chunk.accel_m_s2[rows], chunk.gyro_rad_s[rows], chunk.valid[rows], chunk.dt_s[rows])
        whole.update_batch(*batch)
        halves.predict_batch(*batch)
        predicted = halves.angle_rad
        halves.measure_pending()
        moved.append(np.abs(halves.angle_rad - predicted).max())
        np.testing.assert_array_equal(halves.angle_rad, whole.angle_rad)
    assert max(moved) > 0.0  # the measurement did happen after the prediction was read
    stale = _new_filter(kinematics, hand_model)
    stale.predict_batch(chunk.accel_m_s2[:5], chunk.gyro_rad_s[:5], chunk.valid[:5], chunk.dt_s[:5])
    stale.update(chunk.accel_m_s2[5], chunk.gyro_rad_s[5], chunk.valid[5], chunk.dt_s[5])  # not due a measurement
    after_the_step = stale.angle_rad
    stale.measure_pending()
    assert stale.angle_rad is after_the_step  # the first batch's measurement is gone, not fused late


def test_a_hand_without_some_imus_keeps_the_batched_path_and_the_other_joints_as_they_were(kinematics, hand_model):
    """A pinch hand (thumb and index only), fused in batches: the absent IMUs' samples, garbage or
    missing, change nothing; the measurable joints are estimated exactly as the sample-by-sample
    filter estimates them when told the absent IMUs are invalid; the rest are never measured and
    never rate-known. (What the batched path saves: bench/bench_scene_sim.py.)"""
    chunk = _scenario(kinematics, hand_model, 10, 1000.0).chunk(2000)
    every = TOLD.gravity_every  # batches as long as the measurement's period: the exact case
    frames = JointFrames.from_kinematics(kinematics)
    kept = [IMU_NAMES.index(name) for name in ("palm_base", "right_palm", "thumb_proximal", "thumb_distal")]
    kept += [IMU_NAMES.index(name) for name in ("index_proximal", "index_distal")]
    absent = np.ones(NUM_IMUS, dtype=bool)
    absent[kept] = False
    measurable = ~(absent[frames.parent_imu] | absent[frames.child_imu])
    present_valid = chunk.valid & ~absent
    garbage = (
        np.where(absent[None, :, None], 1e6, chunk.accel_m_s2),
        np.where(absent[None, :, None], np.nan, chunk.gyro_rad_s),
    )

    told = HingeFilter(frames, TOLD, hand_model.rest_angle_rad, absent_imus=absent)
    expected = _track(_new_filter(kinematics, hand_model), dataclasses.replace(chunk, valid=present_valid))[
        every - 1 :: every
    ]
    estimate = _track_in_batches(told, dataclasses.replace(chunk, accel_m_s2=garbage[0], gyro_rad_s=garbage[1]), every)
    np.testing.assert_allclose(estimate[:, measurable], expected[:, measurable], rtol=0, atol=1e-9)
    error = np.rad2deg(estimate - chunk.angle_rad[every - 1 :: every])[1000 // every :, measurable]
    assert np.sqrt(np.mean(error**2)) < 0.7
    assert not (told.rate_known[~measurable] | told.gravity_used[~measurable]).any()
    assert told.rate_known[measurable].all()


def test_batches_with_bad_samples_fall_back_to_single_updates(kinematics, hand_model):
    """5 % dropped samples: batches of 5 track as well as the targets demand, and no state is corrupted."""
    rate = 1000.0
    chunk = _scenario(kinematics, hand_model, 6, rate, drop_probability=0.05).chunk(int(15 * rate))
    estimator = _new_filter(kinematics, hand_model)
    error = np.rad2deg(_track_in_batches(estimator, chunk, 5) - chunk.angle_rad[4::5])[int(rate / 5) :]
    assert np.sqrt(np.mean(error**2)) < 0.8
    assert np.abs(error).max() < 5.0
    assert np.isfinite(estimator.angle_std_rad).all()


def test_dropped_samples_and_jittered_timestamps_are_survived(kinematics, hand_model):
    """5 % of samples lost per IMU (a joint misses 10 %): measured here about 0.6 deg RMS, 3.3 deg max."""
    rate = 200.0
    chunk = _scenario(kinematics, hand_model, 6, rate, drop_probability=0.05).chunk(int(20 * rate))
    assert 0.9 < chunk.valid.mean() < 0.99
    error = np.rad2deg(_track(_new_filter(kinematics, hand_model), chunk) - chunk.angle_rad)[int(rate) :]
    assert np.sqrt(np.mean(error**2)) < 0.8
    assert np.abs(error).max() < 5.0


@pytest.mark.parametrize("gyro_bias_deg_s", [0.5, 2.0])  # the benchmark's, and the noise sweep's largest
def test_learns_each_joint_rate_bias_online(kinematics, hand_model, gyro_bias_deg_s):
    rate = 200.0
    scenario = _scenario(
        kinematics,
        hand_model,
        7,
        rate,
        gyro_bias_std_rad_s=np.deg2rad(gyro_bias_deg_s),
        gyro_bias_drift_std_rad_s=0.0,
    )
    estimator = _new_filter(kinematics, hand_model)
    _track(estimator, scenario.chunk(int(30 * rate)))
    frames = JointFrames.from_kinematics(kinematics)
    bias = scenario.imus.gyro_bias_constant_rad_s
    true = (frames.child_from_sensor @ bias[JOINT_CHILD_IMU][..., None])[:, 1, 0]
    true -= (frames.parent_from_sensor @ bias[JOINT_PARENT_IMU][..., None])[:, 1, 0]
    assert np.abs(true).max() > np.deg2rad(0.3)  # there is something to learn
    np.testing.assert_allclose(estimator.bias_rad_s, true, atol=np.deg2rad(0.1))
    assert (estimator.bias_std_rad_s < np.deg2rad(0.1)).all()


@pytest.mark.parametrize(
    ("seed", "rate", "gyro_density_deg_s_sqrt_hz"), [(14, 200.0, None), (16, 200.0, None), (17, 1000.0, 0.1)]
)
def test_learns_each_accelerometer_bias_in_its_hinge_plane_online(
    kinematics, hand_model, seed, rate, gyro_density_deg_s_sqrt_hz
):
    """5 mg accelerometer biases (1 sigma per axis) turn each in-plane gravity direction by up to
    about 0.5 deg; learnt from the two in-plane magnitudes as the wrist turns the hinge planes, they
    are removed, and the angles come out about half as far off as without. A noisy gyro sampled
    fast, sample by sample, is measured only as often as its lever-arm noise lets a measurement
    tell a bias, so its angles gain as much."""
    told, imu = TOLD, {"accel_bias_std_m_s2": 0.05}
    if gyro_density_deg_s_sqrt_hz is not None:
        imu["gyro_noise_rad_s"] = float(np.deg2rad(gyro_density_deg_s_sqrt_hz) * np.sqrt(rate))
        told = dataclasses.replace(TOLD, gyro_noise_rad_s=imu["gyro_noise_rad_s"])
    scenario = _scenario(kinematics, hand_model, seed, rate, **imu)
    chunk = scenario.chunk(int((40 if gyro_density_deg_s_sqrt_hz is None else 20) * rate))
    rms_deg = {}
    for prior in (0.0, 0.05):
        estimator = _new_filter(kinematics, hand_model, dataclasses.replace(told, accel_bias_std_m_s2=prior))
        error = np.rad2deg(_track(estimator, chunk) - chunk.angle_rad)[int(rate) :]
        rms_deg[prior] = float(np.sqrt(np.mean(error**2)))
    assert rms_deg[0.05] < 0.7 * rms_deg[0.0], rms_deg
    if gyro_density_deg_s_sqrt_hz is not None:
        return  # the noisy gyro's biases are learnt less closely; the angles are what it is for
    frames = JointFrames.from_kinematics(kinematics)
    bias = scenario.imus.accel_bias_m_s2

    def in_plane(rotation, vectors):
        return np.einsum("jb,jb->j", rotation[:, 0], vectors) - 1j * np.einsum("jb,jb->j", rotation[:, 2], vectors)

    true = np.stack(
        [
            in_plane(frames.parent_from_sensor, bias[JOINT_PARENT_IMU]),
            in_plane(frames.child_from_sensor, bias[JOINT_CHILD_IMU]),
        ],
        axis=1,
    )
    learnt_off = np.abs(estimator.accel_bias_in_plane_m_s2 - true)
    assert np.median(learnt_off) < 0.7 * np.median(np.abs(true)), (learnt_off, true)
    assert learnt_off.max() < 0.1  # none learnt as something else: twice the prior's 1 sigma


def test_no_accelerometer_bias_is_learnt_when_its_prior_is_zero(kinematics, hand_model):
    rate = 200.0
    chunk = _scenario(kinematics, hand_model, 14, rate, accel_bias_std_m_s2=0.05).chunk(int(5 * rate))
    estimator = _new_filter(kinematics, hand_model, dataclasses.replace(TOLD, accel_bias_std_m_s2=0.0))
    _track(estimator, chunk)
    assert not estimator.accel_bias_in_plane_m_s2.any()
    with pytest.raises(ValueError, match="accel_bias_std_m_s2 must be >= 0"):
        EstimatorSettings(accel_bias_std_m_s2=-0.01)


def test_only_a_joint_that_is_still_with_all_it_hangs_from_learns_accelerometer_biases(kinematics, hand_model):
    """A moving finger's accelerations are not known well enough to learn a bias from: the joint
    that turns and the one hanging from it learn nothing, every other joint does."""
    estimator = _new_filter(kinematics, hand_model, dataclasses.replace(TOLD, accel_bias_std_m_s2=0.05))
    bias = np.random.default_rng(3).normal(0.0, 0.05, (NUM_IMUS, 3))
    moving = joint_index("middle_proximal")
    rate = np.zeros(12)
    rate[moving] = 0.5  # 29 deg/s, ten times the stillness learning needs
    angle, valid, dt = hand_model.rest_angle_rad.copy(), np.ones(NUM_IMUS, dtype=bool), 1e-3
    for _ in range(int(1.5 / dt)):
        angle = angle + rate * dt
        accel, gyro = _ideal_samples(kinematics, angle, rate)
        estimator.update(accel + bias, gyro, valid, dt)
    learnt = np.abs(estimator.accel_bias_in_plane_m_s2).max(axis=1)
    hanging = np.array([moving, joint_index("middle_distal")])
    assert not learnt[hanging].any()
    assert (np.delete(learnt, hanging) > 0.0).all(), learnt
    with pytest.raises(ValueError, match="still_rate_rad_s must be >= 0"):
        EstimatorSettings(still_rate_rad_s=-1.0)


def _ideal_samples(kinematics, angle_rad, rate_rad_s):
    """Noise-free sensor-frame samples of a hand at rest on the table (palm down)."""
    world, omega = kinematics.segment_motion(angle_rad, rate_rad_s)
    mounting_t = np.swapaxes(kinematics.imu_mounting, -1, -2)
    accel = mounting_t @ (np.swapaxes(world, -1, -2) @ -GRAVITY_WORLD_M_S2)[..., None]
    return accel[..., 0], (mounting_t @ omega[..., None])[..., 0]


def test_the_angle_is_continuous_beyond_180_degrees(kinematics, hand_model):
    estimator = _new_filter(kinematics, hand_model, EstimatorSettings())
    joint = joint_index("index_distal")
    rate = np.zeros(12)
    rate[joint] = 2.0
    angle = hand_model.rest_angle_rad.copy()
    dt = 1e-3
    for _ in range(int(2.5 / dt)):  # +5 rad: through 180 deg and on to about 330 deg
        angle = angle + rate * dt
        accel, gyro = _ideal_samples(kinematics, angle, rate)
        estimator.update(accel, gyro, np.ones(13, dtype=bool), dt)
    assert angle[joint] > np.deg2rad(300)
    np.testing.assert_allclose(estimator.angle_rad, angle, atol=np.deg2rad(0.2))


def test_a_hinge_vertical_from_the_start_stays_unknown_until_it_turns(kinematics, hand_model):
    """Hanging fingers down, the palm joints' hinges are vertical: what their IMUs see in the hinge
    plane is their accelerometers' bias and noise, the same in every sample, and no angle. They stay
    unknown (no lock on the bias), and are measured right once the hand tilts."""
    rng = np.random.default_rng(7)
    bias_m_s2 = rng.normal(0.0, 0.02, (NUM_IMUS, 3))  # 2 mg per axis
    palms = [joint_index("left_palm"), joint_index("right_palm")]
    estimator = _new_filter(kinematics, hand_model, EstimatorSettings())
    angle, still = hand_model.rest_angle_rad, np.zeros(12)
    for pitch_deg, seconds in ((90.0, 2.0), (60.0, 1.0)):
        mounted = dataclasses.replace(kinematics, palm_base_in_world=rot_y(np.deg2rad(pitch_deg)))
        accel, gyro = _ideal_samples(mounted, angle, still)
        for _ in range(int(seconds / 1e-3)):
            noisy = accel + bias_m_s2 + rng.normal(0.0, 0.05, accel.shape)
            estimator.update(noisy, gyro + rng.normal(0.0, 0.005, gyro.shape), np.ones(13, dtype=bool), 1e-3)
        if pitch_deg == 90.0:
            assert (estimator.angle_std_rad[palms] > 1.0).all(), estimator.angle_std_rad[palms]
            fingers = np.setdiff1d(np.arange(12), palms)
            assert np.rad2deg(np.abs(estimator.angle_rad - angle)[fingers]).max() < 2.0
    np.testing.assert_allclose(estimator.angle_rad[palms], angle[palms], atol=np.deg2rad(2.0))


def test_bad_samples_are_rejected_without_corrupting_the_state(kinematics, hand_model):
    estimator = _new_filter(kinematics, hand_model, EstimatorSettings())
    angle = hand_model.rest_angle_rad + 0.3
    accel, gyro = _ideal_samples(kinematics, angle, np.zeros(12))
    valid = np.ones(13, dtype=bool)
    for _ in range(200):
        estimator.update(accel, gyro, valid, 1e-3)
    np.testing.assert_allclose(estimator.angle_rad, angle, atol=1e-3)
    before = estimator.angle_rad.copy()
    touched = np.flatnonzero((JOINT_PARENT_IMU == 5) | (JOINT_CHILD_IMU == 5))
    full_scale_accel = 16 * 9.80665
    for mutate in (
        lambda a, g: a.__setitem__((5, 0), np.nan),
        lambda a, g: g.__setitem__((5, 2), np.inf),
        lambda a, g: a.__setitem__((5, 1), full_scale_accel),  # saturated
        lambda a, g: g.__setitem__((5, 0), -np.deg2rad(2000.0)),
    ):
        bad_accel, bad_gyro = accel.copy(), gyro.copy()
        mutate(bad_accel, bad_gyro)
        estimator.update(bad_accel, bad_gyro, valid, 1e-3)
        assert np.isfinite(estimator.angle_rad).all() and np.isfinite(estimator.angle_std_rad).all()
        np.testing.assert_allclose(estimator.angle_rad[touched], before[touched], atol=1e-4)
    flagged = valid.copy()
    flagged[5] = False
    garbage = np.full_like(accel, 1e3)
    estimator.update(garbage, garbage, np.zeros(13, dtype=bool), 1e-3)  # all flagged invalid
    for dt in (0.0, -1e-3, np.nan, np.inf):
        estimator.update(accel, gyro, valid, dt)
    np.testing.assert_allclose(estimator.angle_rad, before, atol=1e-4)
    # ... and it recovers as soon as good samples return.
    for _ in range(50):
        estimator.update(accel, gyro, valid, 1e-3)
    np.testing.assert_allclose(estimator.angle_rad, angle, atol=1e-3)


def test_a_joint_with_an_unknown_rate_coasts_to_a_hold_and_grows_uncertain(kinematics, hand_model):
    estimator = _new_filter(kinematics, hand_model, EstimatorSettings())
    accel, gyro = _ideal_samples(kinematics, hand_model.rest_angle_rad, np.zeros(12))
    valid = np.ones(13, dtype=bool)
    for _ in range(100):
        estimator.update(accel, gyro, valid, 1e-3)
    settled = estimator.angle_std_rad.copy()
    silent = IMU_NAMES.index("ring_proximal")
    as_child, as_parent = silent == JOINT_CHILD_IMU, silent == JOINT_PARENT_IMU
    valid[silent] = False
    estimator.update(accel, gyro, valid, 1e-3)
    assert (estimator.angle_std_rad[as_child] > settled[as_child]).all()
    # Where the silent IMU is the parent, its last sample stands in: that joint's rate stays known.
    assert not estimator.rate_known[as_child].any() and estimator.rate_known[~as_child].all()
    # Moving when the IMU goes silent: the last rate carries on, fading to a hold.
    rate = np.zeros(12)
    rate[as_child] = 1.0
    moving = _ideal_samples(kinematics, hand_model.rest_angle_rad, rate)
    valid[silent] = True
    estimator.update(*moving, valid, 1e-3)
    valid[silent] = False
    estimator.update(*moving, valid, 1e-3)
    assert 0.9 < estimator.velocity_rad_s[as_child].min() < 1.0
    assert np.abs(estimator.velocity_rad_s[as_parent]).max() < 1e-6  # carried along, not moving itself
    angle = estimator.angle_rad.copy()
    coast_s, hold_s = estimator.settings.coast_time_s, estimator.settings.gyro_hold_s
    for step in range(round(10 * coast_s / 1e-3)):
        estimator.update(*moving, valid, 1e-3)
        if step == round(hold_s / 1e-3):
            assert not estimator.rate_known[as_parent].any()  # a parent's sample stands in only so long
    assert np.abs(estimator.velocity_rad_s[as_child]).max() < 1e-4
    assert np.abs(estimator.angle_rad - angle).max() < 1.1 * coast_s  # coasted coast_time_s' worth of 1 rad/s
    assert (estimator.angle_std_rad[as_child] > np.deg2rad(10.0)).all()  # and knows it no longer knows


@pytest.mark.parametrize("silent_imu", ["middle_proximal", "middle_distal"])
def test_a_gap_in_one_imu_during_an_acceleration_is_bridged_by_a_straight_line(kinematics, hand_model, silent_imu):
    """The middle finger's joints accelerate steadily at 100 Hz; one IMU misses four samples. Once it
    reports again, the angles are those of the filter that missed nothing: a joint whose child was
    silent has coasted, one whose parent was silent (the proximal segment's IMU, for the distal joint)
    has used the parent's last sample, and both are corrected by the straight line from the last
    sample to the next (exact for a steady acceleration). Gravity is given almost no weight, so the
    rates decide."""
    settings = EstimatorSettings(accel_noise_m_s2=1e4)
    whole, gapped = _new_filter(kinematics, hand_model, settings), _new_filter(kinematics, hand_model, settings)
    middle = [joint_index("middle_proximal"), joint_index("middle_distal")]
    dt_s, valid = 0.01, np.ones(13, dtype=bool)
    for step in range(20):
        rate = np.zeros(12)
        rate[middle] = [100.0 * step * dt_s, -60.0 * step * dt_s]  # rad/s, from rest: a pneumatic start
        sample = _ideal_samples(kinematics, hand_model.rest_angle_rad, rate)
        whole.update(*sample, valid, dt_s)
        gapped_valid = valid.copy()
        gapped_valid[IMU_NAMES.index(silent_imu)] = not 8 <= step < 12
        gapped.update(*sample, gapped_valid, dt_s)
        if step == 11:
            assert np.abs(gapped.angle_rad - whole.angle_rad).max() > 0.01  # the gap shows while it lasts ...
    np.testing.assert_allclose(gapped.angle_rad, whole.angle_rad, atol=1e-4)  # ... and not after it


def test_ten_minutes_of_motion_show_no_growth_of_error(kinematics, hand_model):
    """Ten simulated minutes (100 Hz, drifting biases, turning wrist): the error does not grow,
    nothing turns NaN, the covariance stays bounded (bench_estimator.py runs a full hour)."""
    rate = 100.0
    scenario = _scenario(kinematics, hand_model, 8, rate)
    estimator = _new_filter(kinematics, hand_model)
    window_rms = []
    for _ in range(5):  # five 2-minute windows
        squared, count = 0.0, 0
        for _ in range(2):
            chunk = scenario.chunk(int(60 * rate))
            error = _track_in_batches(estimator, chunk, 5) - chunk.angle_rad[4::5]  # as the driver fuses them
            assert np.isfinite(error).all()
            squared, count = squared + float(np.sum(error**2)), count + error.size
        window_rms.append(np.rad2deg(np.sqrt(squared / count)))
        assert np.isfinite(estimator.angle_std_rad).all() and (estimator.angle_std_rad < 0.05).all()
        assert (estimator.bias_std_rad_s < np.deg2rad(0.2)).all()
    assert max(window_rms) < 0.7
    assert window_rms[-1] < 1.5 * window_rms[0] + 0.1, window_rms


@pytest.mark.parametrize(("fused_imus", "rms_deg", "max_deg"), [(list(range(13)), 0.4, 2.0), ([0, 11, 12], 1.0, 5.0)])
def test_imus_that_send_quaternions_are_fused_too(kinematics, hand_model, fused_imus, rms_deg, max_deg):
    """IMUs reporting an on-board fusion's orientation (0.2 deg noise, heading drifting at 1 deg/s): a hand of
    them only is as accurate as one of raw IMUs; mixed with raw ones, a joint compares fused gravity
    with gravity plus the wrist's acceleration, which costs accuracy (measured: 0.9 deg RMS)."""
    from osor_estimator.quaternion_imus import QuaternionImus
    from osor_kinematics import quaternion as quat
    from osor_kinematics.rotations import from_yaw_pitch_roll

    rate = 200.0
    scenario = _scenario(kinematics, hand_model, 12, rate)
    chunk = scenario.chunk(int(20 * rate))
    mask = np.zeros(13, dtype=bool)
    mask[fused_imus] = True
    world = kinematics.segment_orientations(chunk.angle_rad, chunk.palm_base_in_world) @ scenario.imus.mounting
    heading = from_yaw_pitch_roll(np.stack([np.deg2rad(1.0) * chunk.time_s, 0 * chunk.time_s, 0 * chunk.time_s], 1))
    fused = quat.from_matrix(heading[:, None] @ world[:, mask])
    wobble = np.random.default_rng(3).normal(0.0, np.deg2rad(0.2), (*fused.shape[:-1], 3))  # the fusion's own noise
    fused = quat.multiply(fused, quat.from_rotation_vector(wobble))
    fused = np.round(fused * 32767) / 32767  # the wire's resolution
    adapter = QuaternionImus(mask)
    estimator = HingeFilter(
        JointFrames.from_kinematics(kinematics), TOLD, hand_model.rest_angle_rad, gravity_only_imus=mask
    )
    estimate = np.empty_like(chunk.angle_rad)
    for k in range(chunk.time_s.size):
        accel, gyro = chunk.accel_m_s2[k].copy(), chunk.gyro_rad_s[k].copy()
        accel[mask], gyro[mask] = adapter.convert(fused[k], chunk.valid[k, mask], chunk.dt_s[k])
        estimator.update(accel, gyro, chunk.valid[k], chunk.dt_s[k])
        estimate[k] = estimator.angle_rad
    error = np.rad2deg(estimate - chunk.angle_rad)[int(rate) :]
    print("QUAT", fused_imus, np.sqrt(np.mean(error**2)), np.abs(error).max())
    assert np.sqrt(np.mean(error**2)) < rms_deg
    assert np.abs(error).max() < max_deg
    # Garbage (a non-unit quaternion) is rejected, not fused.
    accel, gyro = adapter.convert(np.array([[0.5, 0.0, 0.0, 0.0]] * mask.sum()), np.ones(mask.sum(), dtype=bool), 0.005)
    assert np.isnan(accel).all() and np.isnan(gyro).all()


def test_fused_orientations_follow_the_hand_and_stay_unit(kinematics, hand_model):
    """Palm attitude plus estimated joint angles: every IMU's tilt (its gravity direction) within 2 deg
    of the truth through two minutes of a turning wrist, quaternions of unit norm."""
    from osor_estimator.palm_attitude import PalmAttitude
    from osor_kinematics import quaternion as quat

    rate = 100.0
    scenario = _scenario(kinematics, hand_model, 13, rate)
    estimator, attitude = _new_filter(kinematics, hand_model), PalmAttitude(kinematics)
    worst_tilt_deg = 0.0
    for _ in range(2):
        chunk = scenario.chunk(int(60 * rate))
        _track_in_batches(estimator, chunk, 5)  # as the driver fuses them
        for k in range(chunk.time_s.size):
            attitude.update(chunk.accel_m_s2[k, 0], chunk.gyro_rad_s[k, 0], bool(chunk.valid[k, 0]), chunk.dt_s[k])
        fused = attitude.sensor_orientations(estimator.angle_rad)
        assert np.abs(np.linalg.norm(fused, axis=1) - 1.0).max() < 1e-12
        assert abs(np.linalg.norm(attitude.quaternion) - 1.0) < 1e-12
        true = (
            kinematics.segment_orientations(chunk.angle_rad[-1], chunk.palm_base_in_world[-1]) @ scenario.imus.mounting
        )
        up_fused = quat.rotate(quat.conjugate(fused), np.array([0.0, 0.0, 1.0]))
        up_true = np.swapaxes(true, 1, 2)[:, :, 2]
        tilt = np.rad2deg(np.arccos(np.clip(np.sum(up_fused * up_true, axis=1), -1.0, 1.0)))
        worst_tilt_deg = max(worst_tilt_deg, float(tilt.max()))
    assert worst_tilt_deg < 2.0, worst_tilt_deg
