"""``osor calibrate``: fit every joint's hinge axes and zero offsets to a recorded motion, or (with
``--actuators``) every joint's actuator parameters to a pressure sweep.

Joint frames: record with the IMU topics at a useful rate (``imu_rate_hz`` 100 or more), the hand
vented and still for the first ``--rest-seconds`` (the reference: the printed rest angles of the
AOB model), then moved through its range with the wrist turning. The fitted frames go to
``--output``; point the driver's ``joint_frames_file`` parameter at it.

Actuators: sweep the running graph's chambers (osor_actuator.sweep; the graph started with
``osor up --nodes driver``), or read a recording of such a sweep, and fit rest angle, stiffness,
closing and hysteresis factors of each joint (osor_actuator.fit). The fit goes to ``--output``;
point the gesture node's ``actuator_calibration_file`` parameter at it. ``--plot`` draws the
measured curves with the fitted and the nominal model.
"""

from __future__ import annotations

import datetime
import sys
from pathlib import Path

import numpy as np

from osor_actuator import load_hand_model, load_hysteresis
from osor_actuator.calibration import save_actuator_calibration
from osor_actuator.fit import CalibrationError, compared_samples, fit_actuators, predicted_angles
from osor_actuator.sweep import ActuatorSweep, SweepError, last_sweep_span
from osor_analysis.recorded import read_recorded_hand, read_recorded_imus
from osor_estimator import JointFrames
from osor_estimator.calibration import calibrate
from osor_estimator.frames_file import save_joint_frames
from osor_kinematics import load_hand_kinematics
from osor_record.scan import RecordingReadError

from .outputs import unwritable

#: Fewer motion samples than this cannot constrain 12 axis pairs.
MIN_MOTION_SAMPLES = 200
#: A recorded sweep is read at this sample period (the live sweep's command period).
RECORDED_PERIOD_S = 0.02


def run_calibrate(recording: Path, output: Path, rest_seconds: float, namespace: str) -> int:
    if problem := unwritable(output):
        print(f"osor calibrate: cannot write {output}: {problem}", file=sys.stderr)
        return 1
    try:
        series = read_recorded_imus(recording, namespace)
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


def run_calibrate_actuators(
    recording: Path | None, output: Path, plot: Path | None, rate_kpa_s: float, namespace: str
) -> int:
    """Sweep the running graph (or read ``recording``), fit, write ``output`` (and ``plot``)."""
    for path in (output, plot):
        if path is not None and (problem := unwritable(path)):
            print(f"osor calibrate: cannot write {path}: {problem}", file=sys.stderr)
            return 1
    try:
        if recording is None:
            pressure, angle, source = _sweep_live(namespace, ActuatorSweep(rate_pa_s=rate_kpa_s * 1e3))
        else:
            pressure, angle = _recorded_sweep(recording, namespace)
            source = str(recording)
        fit = fit_actuators(pressure, angle)
    except (CalibrationError, RecordingReadError, SweepError) as error:
        print(f"osor calibrate: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("osor calibrate: interrupted; the chambers were vented and nothing was written", file=sys.stderr)
        return 130
    stamp = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    note = f"{stamp}, from {source} ({len(pressure)} samples)\n{fit.summary()}"
    try:
        save_actuator_calibration(fit.calibration, output, note)
    except OSError as error:
        print(f"osor calibrate: cannot write {output}: {error.strerror}", file=sys.stderr)
        return 1
    print(f"{fit.summary()}\nwrote {output}; point the gesture node's actuator_calibration_file at it")
    if plot is not None:
        from .actuator_plot import plot_actuator_fit

        # The samples as the fit paired them, so that the curves and the errors in the titles agree.
        pressure, angle = fit.paired(pressure, angle)
        samples = compared_samples(len(pressure))
        nominal, fitted = (
            predicted_angles(load_hand_model(calibration=c), load_hysteresis(calibration=c), pressure, samples)
            for c in (None, fit.calibration)
        )
        plot_actuator_fit(
            fit, plot, pressure_pa=pressure[samples], angle_rad=angle[samples], nominal_rad=nominal, fitted_rad=fitted
        )
        print(f"wrote {plot}")
    return 0


def _sweep_live(namespace: str, sweep: ActuatorSweep) -> tuple[np.ndarray, np.ndarray, str]:
    from tqdm import tqdm

    from .actuator_sweep import sweep_running_hand

    print(f"sweeping every chamber of the hand under {namespace} ({sweep.duration_s:.0f} s)", file=sys.stderr)
    with tqdm(total=round(sweep.duration_s), unit="s", desc="sweep", disable=None) as bar:

        def progress(elapsed_s: float) -> None:
            bar.update(max(0, int(elapsed_s) - bar.n))

        samples = sweep_running_hand(namespace, sweep, progress)
    return samples.pressure_pa, samples.angle_rad, f"a sweep of the hand under {namespace}"


def _recorded_sweep(recording: Path, namespace: str) -> tuple[np.ndarray, np.ndarray]:
    """The recording's pressures and joint angles at RECORDED_PERIOD_S over its last sweep: the
    span a live sweep fits, from its first rest to the last setpoint not vented (or, without
    recorded setpoints, all of it). The vent after a sweep, the hand at rest around it and an
    earlier sweep (one cut short, too) are left out."""
    hand = read_recorded_hand(recording, namespace)
    if not len(hand.angle_rad) or not len(hand.pressure_pa):
        raise RecordingReadError(f"{recording} has no joint_states or no chamber_pressures under {namespace}")
    start_s = max(hand.angle_rad.time_s[0], hand.pressure_pa.time_s[0])
    end_s = min(hand.angle_rad.time_s[-1], hand.pressure_pa.time_s[-1])
    span = last_sweep_span(hand.setpoint_pa.time_s[np.any(hand.setpoint_pa.values != 0.0, axis=1)])
    if span is not None:
        start_s, end_s = max(start_s, span[0]), min(end_s, span[1])
    times = np.arange(start_s, end_s, RECORDED_PERIOD_S)
    return hand.pressure_pa.at(times), hand.angle_rad.at(times)
