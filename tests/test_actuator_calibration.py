"""The actuator calibration: the sweep, the fit against prints whose parameters are known, and the
calibration file (osor_actuator.sweep, .fit, .calibration), without ROS."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from osor_actuator import load_hand_model, load_hysteresis
from osor_actuator.calibration import calibration_of, load_actuator_calibration, save_actuator_calibration
from osor_actuator.fit import CalibrationError, fit_actuators, predicted_angles
from osor_actuator.hand import DISTAL, PALMS, PROXIMAL
from osor_actuator.hysteresis import PlayHysteresis
from osor_actuator.model_config import ManufacturingSpread
from osor_actuator.sweep import SWEEP_GROUPS, ActuatorSweep, last_sweep_span
from osor_cli.configuration import check_configuration
from osor_cli.main import main
from osor_config import ConfigError
from osor_driver.core import DriverSettings
from osor_estimator import EstimatorSettings
from osor_gestures.library import load_gesture_library
from osor_gestures.planner import plan_gesture, planning_model
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, JOINT_NAMES, joint_index
from osor_sim.settings import load_sim_settings

from .simhand import SimulatedHand, run_sweep

SAMPLE_PERIOD_S = 0.02


def _print(seed: int, modulus_std: float = 0.06, rest_std_deg: float = 2.0):
    """A printed hand with spread (twice the simulator's default), and its own parameters."""
    rng = np.random.default_rng(seed)
    truth = load_hand_model(spread=ManufacturingSpread(modulus_std, np.deg2rad(rest_std_deg)), rng=rng)
    return truth, calibration_of(truth, load_hand_model())


def _quasi_static_sweep(truth, seed: int, lag_samples: int = 0, noise_deg: float = 0.3):
    """Measured pressures and angles of a sweep of ``truth`` (its hysteresis included), with sensor
    noise and the angles ``lag_samples`` behind."""
    rng = np.random.default_rng(seed)
    sweep = ActuatorSweep()
    pressure = sweep.pressures(np.arange(0.0, sweep.duration_s, SAMPLE_PERIOD_S))
    angle = predicted_angles(truth, load_hysteresis(), pressure)
    angle = np.concatenate([np.repeat(angle[:1], lag_samples, axis=0), angle[: len(angle) - lag_samples]])
    return (
        pressure + rng.normal(0.0, 100.0, pressure.shape),
        angle + rng.normal(0.0, np.deg2rad(noise_deg), angle.shape),
    )


def test_the_sweep_takes_each_group_through_both_limits_from_and_back_to_vented():
    sweep = ActuatorSweep()
    time_s = np.arange(0.0, sweep.duration_s + 1e-9, 0.01)
    pressure = sweep.pressures(time_s)
    assert pressure.min() >= DEFAULT_MIN_PRESSURE_PA and pressure.max() <= DEFAULT_MAX_PRESSURE_PA
    np.testing.assert_array_equal(pressure[0], 0.0)
    np.testing.assert_array_equal(sweep.pressures(sweep.duration_s), 0.0)
    assert sorted(j for group in SWEEP_GROUPS for j in group) == list(range(12))
    rate = np.abs(np.diff(pressure, axis=0)).max() / 0.01
    assert rate <= sweep.rate_pa_s * 1.001
    for number, group in enumerate(SWEEP_GROUPS):
        inside = (time_s >= number * sweep.group_duration_s) & (time_s < (number + 1) * sweep.group_duration_s)
        others = [j for j in range(12) if j not in group]
        assert np.all(pressure[np.ix_(inside, others)] == 0.0)
        assert np.isclose(pressure[inside][:, list(group)].max(), DEFAULT_MAX_PRESSURE_PA)
        assert np.isclose(pressure[inside][:, list(group)].min(), DEFAULT_MIN_PRESSURE_PA)
    with pytest.raises(ValueError, match="positive rate"):
        ActuatorSweep(rate_pa_s=0.0)


@pytest.mark.parametrize("changes_only", [False, True])
def test_a_recording_is_read_over_its_last_sweep_not_one_cut_short_before_it(changes_only):
    """Setpoints as a recording holds them: every period, or only where they change (holds at an
    extreme then leave the longest pauses). A sweep cut short 0.6 s in, vented, and 3 s later the
    whole sweep: only the last one is the span."""
    sweep = ActuatorSweep(rate_pa_s=140e3)
    period_s = np.arange(0.0, sweep.duration_s, SAMPLE_PERIOD_S)
    cut = period_s[period_s < sweep.rest_s + 0.6]
    start_s = cut[-1] + 3.0
    time_s = np.concatenate([cut, start_s + period_s])
    pressure = np.concatenate([sweep.pressures(cut), sweep.pressures(period_s)])
    kept = np.ones(len(time_s), dtype=bool)
    if changes_only:
        kept[1:] = np.any(np.diff(pressure, axis=0) != 0.0, axis=1)
    commanded_s = time_s[kept & np.any(pressure != 0.0, axis=1)]
    first, last = last_sweep_span(commanded_s, sweep)
    assert first == pytest.approx(start_s, abs=SAMPLE_PERIOD_S)
    assert last == pytest.approx(start_s + sweep.duration_s, abs=2 * SAMPLE_PERIOD_S)
    assert last_sweep_span(commanded_s[commanded_s < start_s], sweep)[1] < start_s  # the cut one alone
    assert last_sweep_span(np.array([]), sweep) is None


def test_a_calibration_of_a_print_s_own_values_builds_that_print():
    truth, own = _print(seed=3)
    calibrated = load_hand_model(calibration=own)
    pressure = np.random.default_rng(0).uniform(-50e3, 140e3, (200, 12))
    np.testing.assert_allclose(
        calibrated.equilibrium(pressure).angle_rad, truth.equilibrium(pressure).angle_rad, atol=1e-10
    )


def test_the_fit_recovers_a_print_s_parameters():
    seed = 11
    truth, own = _print(seed)
    fit = fit_actuators(*_quasi_static_sweep(truth, seed, lag_samples=3))
    calibration = fit.calibration
    assert fit.lag_samples == 3
    fingers = np.r_[PROXIMAL, DISTAL]
    rest_error_deg = np.rad2deg(np.abs(calibration.rest_angle_rad - truth.rest_angle_rad))
    assert rest_error_deg[fingers].max() < 0.1 and rest_error_deg[PALMS].max() < 0.5, rest_error_deg
    assert np.abs(calibration.stiffness_factor - own.stiffness_factor)[fingers].max() < 0.01
    assert np.abs(calibration.stiffness_factor - own.stiffness_factor)[PALMS].max() < 0.05
    true_closing = own.closing_factor
    np.testing.assert_allclose(calibration.closing_factor[fingers], true_closing[fingers], rtol=0.03)
    np.testing.assert_allclose(calibration.hysteresis_factor[fingers], 1.0, atol=0.1)
    # The fitted print explains the sweep to the sensors' noise; the nominal design does not.
    assert np.rad2deg(fit.fitted_rms_rad).max() < 0.45
    assert np.rad2deg(fit.nominal_rms_rad).max() > 2 * np.rad2deg(fit.fitted_rms_rad).max()
    assert "pinky_proximal" in fit.summary() and "3 samples earlier" in fit.summary()


def test_joints_a_sweep_did_not_measure_or_move_are_named():
    truth, _ = _print(seed=5)
    pressure, angle = _quasi_static_sweep(truth, 5)
    angle[:, joint_index("thumb_distal")] = np.nan  # its IMU failed throughout
    with pytest.raises(CalibrationError, match="thumb_distal") as error:
        fit_actuators(pressure, angle)
    assert "ring" not in str(error.value)
    with pytest.raises(CalibrationError, match="shape"):
        fit_actuators(pressure[:, :11], angle[:, :11])
    idle = np.zeros_like(pressure)
    with pytest.raises(CalibrationError, match="left_palm"):
        fit_actuators(idle, np.broadcast_to(truth.rest_angle_rad, idle.shape))


def test_gaps_in_the_measurements_are_left_out_not_fitted():
    truth, own = _print(seed=6)
    pressure, angle = _quasi_static_sweep(truth, 6)
    rng = np.random.default_rng(6)
    angle[rng.random(angle.shape) < 0.1] = np.nan
    pressure[rng.random(len(pressure)) < 0.02] = np.nan
    fit = fit_actuators(pressure, angle)
    assert np.abs(fit.calibration.stiffness_factor - own.stiffness_factor)[np.r_[PROXIMAL, DISTAL]].max() < 0.015


def test_the_calibration_file_round_trips_and_bad_files_name_the_key(tmp_path):
    _, own = _print(seed=7)
    calibration = dataclasses.replace(own, hysteresis_factor=np.full(12, 0.8))
    path = tmp_path / "actuators_calibration.yaml"
    save_actuator_calibration(calibration, path, "a test\nof two lines")
    loaded = load_actuator_calibration(path)
    np.testing.assert_allclose(loaded.rest_angle_rad, calibration.rest_angle_rad, atol=1e-5)
    np.testing.assert_allclose(loaded.stiffness_factor, calibration.stiffness_factor, atol=1e-5)
    np.testing.assert_allclose(loaded.closing_factor, calibration.closing_factor, atol=1e-5)
    np.testing.assert_allclose(loaded.hysteresis_factor, 0.8)
    text = path.read_text()
    for edit, message in (
        (text.replace("pinky_distal:", "pinky_distl:"), "pinky_distl: is not a joint"),
        (text.replace("  right_palm:", "  right_palm_:"), "right_palm_: is not a joint"),
        (text.replace("stiffness_factor: ", "stiffness_factor: 9", 1), "joints.pinky_proximal.stiffness_factor"),
        (text.replace("closing_factor:", "closng_factor:", 1), "closing_factor: missing"),
        (text.replace("hysteresis_factor: 0.8", "hysteresis_factor: 0.8\n    extra: 1", 1), "extra: unknown key"),
    ):
        path.write_text(edit)
        with pytest.raises(ConfigError, match=message):
            load_actuator_calibration(path)
    with pytest.raises(ConfigError, match="cannot read"):
        planning_model(tmp_path / "missing.yaml")


def test_per_chamber_hysteresis_factors_scale_each_chamber_s_loop():
    _, own = _print(seed=8)
    factors = np.ones(12)
    factors[joint_index("index_distal")] = 0.0
    calibration = dataclasses.replace(own, hysteresis_factor=factors)
    pressure = np.concatenate([np.linspace(0, 100e3, 50), np.linspace(100e3, 0, 50)])[:, None] * np.ones(12)
    nominal, scaled = load_hysteresis(), load_hysteresis(calibration=calibration)
    nominal.reset(pressure[0])
    scaled.reset(pressure[0])
    shared, own = nominal.series(pressure), scaled.series(pressure)
    index = joint_index("index_distal")
    np.testing.assert_allclose(own[:, index], pressure[:, index])
    others = [j for j in range(12) if j != index]
    np.testing.assert_allclose(own[:, others], shared[:, others])
    with pytest.raises(ValueError, match="must be > 0"):
        PlayHysteresis(nominal.thresholds, 2.0 * nominal.weights[None].repeat(12, axis=0), nominal.fade_pa, 12)


def test_plans_from_a_calibration_hold_the_print_at_the_targets(tmp_path, kinematics):
    """The calibrated print's plan puts the print at the gesture's angles; the nominal plan does not."""
    truth, own = _print(seed=9)
    path = tmp_path / "calibration.yaml"
    save_actuator_calibration(own, path, "the print's own values")
    library = load_gesture_library(model=load_hand_model(), kinematics=kinematics)
    gesture = library["number_3"]
    calibrated = plan_gesture(gesture, planning_model(path)[0])
    nominal = plan_gesture(gesture, planning_model()[0])
    error_deg = {
        name: np.rad2deg(truth.equilibrium(plan.pressure_pa).angle_rad - plan.target_rad)[plan.active]
        for name, plan in (("calibrated", calibrated), ("nominal", nominal))
    }
    assert np.abs(error_deg["calibrated"]).max() < 0.05
    assert np.abs(error_deg["nominal"]).max() > 1.0


def test_a_sweep_of_the_simulated_hand_calibrates_it(sim_settings, kinematics):
    """The whole chain in simulated time, on a print with twice the default spread and a seed no
    other test uses: firmware, pneumatics and lagging joints, IMUs, the driver's estimate."""
    spread = ManufacturingSpread(
        2 * sim_settings.spread.modulus_relative_std, 2 * sim_settings.spread.rest_angle_std_rad
    )
    settings = dataclasses.replace(sim_settings, seed=77, spread=spread, telemetry_rate_hz=200)
    hand = SimulatedHand(settings, kinematics)
    hand.run(0.5)
    fit = fit_actuators(*run_sweep(hand, ActuatorSweep(rate_pa_s=60e3)))
    truth = hand.plant.actuators.model
    own = calibration_of(truth, load_hand_model())
    rest_error_deg = np.rad2deg(np.abs(fit.calibration.rest_angle_rad - truth.rest_angle_rad))
    assert rest_error_deg.max() < 1.0, dict(zip(JOINT_NAMES, rest_error_deg.round(2), strict=True))
    assert np.abs(fit.calibration.stiffness_factor - own.stiffness_factor).max() < 0.05
    assert np.rad2deg(fit.fitted_rms_rad).mean() < 0.5 * np.rad2deg(fit.nominal_rms_rad).mean()


def test_the_graph_s_configuration_check_reads_the_gesture_node_s_calibration(tmp_path):
    _, own = _print(seed=10)
    calibration_file = tmp_path / "calibration.yaml"
    save_actuator_calibration(own, calibration_file, "for the check")
    params = tmp_path / "nodes.yaml"
    params.write_text(f"gestures:\n  ros__parameters:\n    actuator_calibration_file: {calibration_file}\n")
    check_configuration(params, ["gestures"], simulated=False)
    calibration_file.write_text(calibration_file.read_text().replace("closing_factor: ", "closing_factor: -", 1))
    with pytest.raises(ConfigError, match="closing_factor"):
        check_configuration(params, ["gestures"], simulated=False)


def test_an_output_that_cannot_be_written_is_refused_before_any_sweep(tmp_path, capsys):
    assert main(["calibrate", "--actuators", "--output", str(tmp_path / "missing" / "print.yaml")]) == 1
    assert "no folder" in capsys.readouterr().err
    assert main(["calibrate", "--actuators", "--output", str(tmp_path)]) == 1
    assert "is a folder" in capsys.readouterr().err
    assert main(["calibrate", "--output", str(tmp_path / "frames.yaml")]) == 2
    assert "a recording is needed" in capsys.readouterr().err


@pytest.mark.parametrize("accel_bias_std_m_s2", [0.0, 0.05])
def test_a_sweep_of_a_simulated_print_is_measured_well_enough_to_fit_it(kinematics, accel_bias_std_m_s2):
    """The sweep as ``osor calibrate --actuators`` runs it, on a simulated print whose palm rests on
    the table: the driver's core estimates the angles from the IMUs, within 0.8 deg RMS of the true
    angles on every joint, and the fit explains them to 0.6 deg; accelerometer biases learnt too
    (only while joints are still: learnt in motion, they put joints 2 deg off)."""
    base = load_sim_settings()
    spread = ManufacturingSpread(2 * base.spread.modulus_relative_std, 2 * base.spread.rest_angle_std_rad)
    sim = dataclasses.replace(base, seed=17, ticks_per_wake=4, spread=spread)
    estimator = EstimatorSettings(
        gyro_noise_rad_s=base.imu.gyro_noise_rad_s,
        accel_noise_m_s2=base.imu.accel_noise_m_s2,
        accel_bias_std_m_s2=accel_bias_std_m_s2,
    )
    settings = DriverSettings(absent_imus=sim.imu.absent_imus, estimator=estimator)
    hand = SimulatedHand(sim, kinematics, settings, output_every=5)
    hand.run(1.0)
    sweep, start_s = ActuatorSweep(), hand.now_s
    pressure, measured, measured_at_s = [], [], []
    while hand.now_s - start_s < sweep.duration_s:
        hand.command(sweep.pressures(hand.now_s - start_s))
        hand.run(SAMPLE_PERIOD_S)
        sample = hand.samples[-1]
        pressure.append(sample.pressure_pa)
        measured.append(sample.angle_rad)
        measured_at_s.append(sample.device_time_s)
        del hand.samples[:-1]
    error_deg = np.rad2deg(np.array(measured) - hand.true_angles_rad(np.array(measured_at_s)))
    assert np.sqrt(np.mean(error_deg**2, axis=0)).max() < 0.8
    fit = fit_actuators(np.array(pressure), np.array(measured))
    assert np.rad2deg(fit.fitted_rms_rad).max() < 0.6
