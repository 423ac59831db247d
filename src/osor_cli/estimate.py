"""``osor estimate``: the joint angles again, offline, from a recording's raw IMU topics.

For trying estimator settings or a fitted frames file (``osor calibrate``) on recorded data without
the hand. The output is an MCAP file with the angles as ``<namespace>/joint_states`` (so ``osor
analyze`` and Foxglove read it as they read a live recording), or a CSV table: one row per IMU
frame, the frame's stamp, then each joint's angle and the filter's 1-sigma, in radians.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from osor_estimator import EstimatorSettings, JointFrames
from osor_estimator.offline import OfflineEstimate, estimate_series
from osor_msgs_py.cdr import JointStateCdr
from osor_msgs_py.layout import JOINT_NAMES
from osor_msgs_py.names import JOINT_STATES_TOPIC, TOPIC_TYPES, qualified
from osor_record.recording import Recording, RecordingSettings, check_output
from osor_record.writer import QosSpec, RecordingError

SUFFIXES = (".mcap", ".csv")


def run_estimate(
    recording: Path,
    output: Path,
    *,
    frames: JointFrames,
    settings: EstimatorSettings,
    initial_angle_rad: np.ndarray,
    namespace: str,
    overwrite: bool,
) -> int:
    from osor_analysis.recorded import read_recorded_imus

    if output.suffix not in SUFFIXES:
        print(f"osor estimate: {output}: the output must end in {' or '.join(SUFFIXES)}", file=sys.stderr)
        return 2
    check_output(output, overwrite)
    imu = read_recorded_imus(recording, namespace)
    if imu.stamp_ns.size < 2:
        where = qualified("imu", namespace)
        print(f"osor estimate: {recording} holds no {where}/* frames to estimate from", file=sys.stderr)
        return 1
    estimate = estimate_series(
        imu.stamp_ns,
        imu.accel_m_s2,
        imu.gyro_rad_s,
        imu.valid,
        frames=frames,
        settings=settings,
        initial_angle_rad=initial_angle_rad,
    )
    if output.suffix == ".csv":
        _write_csv(output, imu.stamp_ns, estimate)
    else:
        _write_mcap(output, imu.stamp_ns, estimate, namespace)
    span_s = (imu.stamp_ns[-1] - imu.stamp_ns[0]) * 1e-9
    print(f"wrote {output}: {imu.stamp_ns.size} frames over {span_s:.1f} s")
    return 0


def _write_csv(output: Path, stamp_ns: np.ndarray, estimate: OfflineEstimate) -> None:
    with output.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(["stamp_ns", *(f"{n}_rad" for n in JOINT_NAMES), *(f"{n}_std_rad" for n in JOINT_NAMES)])
        for k in range(stamp_ns.size):
            writer.writerow([int(stamp_ns[k]), *estimate.angle_rad[k].tolist(), *estimate.angle_std_rad[k].tolist()])


def _write_mcap(output: Path, stamp_ns: np.ndarray, estimate: OfflineEstimate, namespace: str) -> None:
    """JointState per frame, logged at its stamp (the frame's time, as the driver stamps it)."""
    topic = qualified(JOINT_STATES_TOPIC, namespace)
    recording = Recording(RecordingSettings(path=output, metadata={"osor_estimate": {"source": "offline"}}))
    recording.add_topic(topic, TOPIC_TYPES[JOINT_STATES_TOPIC], [QosSpec()])
    encoder = JointStateCdr()
    stamps = [int(s) for s in stamp_ns]
    messages = [encoder.encode(s, estimate.angle_rad[k], estimate.velocity_rad_s[k]) for k, s in enumerate(stamps)]
    recording.write_batch(topic, messages, stamps)
    recording.close()
    if recording.failed:
        raise RecordingError(recording.failed)
