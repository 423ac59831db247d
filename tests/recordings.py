"""Recordings of the simulated hand made in simulated time, without ROS, for the recording and
analysis tests: the driver's core on the simulated firmware (``simhand``), its samples encoded as
the driver publishes them (``osor_msgs_py.cdr``) and written by the recorder's ``Recording``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_kinematics import HandKinematics
from osor_msgs_py.cdr import ChamberArrayCdr, ImuCdr, JointStateCdr
from osor_msgs_py.layout import IMU_NAMES
from osor_msgs_py.names import (
    CHAMBER_PRESSURES_TOPIC,
    IMU_TOPICS,
    JOINT_STATES_TOPIC,
    PRESSURE_SETPOINTS_TOPIC,
    TOPIC_TYPES,
    qualified,
)
from osor_record.recording import Recording, RecordingSettings
from osor_record.writer import QosSpec
from osor_sim.settings import SimSettings

from .simhand import SimulatedHand

#: (seconds after the start, 12 setpoints in Pa): a few gestures' worth of steps, vacuum included.
DEFAULT_SCRIPT: tuple[tuple[float, np.ndarray], ...] = (
    (0.5, np.full(12, 60e3)),
    (2.5, np.full(12, 120e3)),
    (4.5, np.zeros(12)),
    (6.5, np.full(12, -30e3)),
    (8.5, np.full(12, 90e3)),
)


@dataclass(frozen=True)
class SessionRecording:
    path: Path
    seconds: float
    script: tuple[tuple[float, np.ndarray], ...]
    messages: dict[str, int]  # per topic, as written


def record_session(
    path: Path,
    sim_settings: SimSettings,
    kinematics: HandKinematics,
    *,
    seconds: float = 10.5,
    script: tuple[tuple[float, np.ndarray], ...] = DEFAULT_SCRIPT,
    every: dict[str, int] | None = None,
    chunk_seconds: float = 0.5,
) -> SessionRecording:
    """Run the simulated hand through ``script`` and record it as the graph would (1 kHz telemetry
    decimated per topic by ``every``: joint states 200 Hz, pressures 100 Hz, IMUs 50 Hz)."""
    every = {"joints": 5, "pressures": 10, "imus": 20} | (every or {})
    hand = SimulatedHand(sim_settings, kinematics)
    recording = Recording(RecordingSettings(path=path, chunk_seconds=chunk_seconds))
    topics = {
        "joints": qualified(JOINT_STATES_TOPIC),
        "pressures": qualified(CHAMBER_PRESSURES_TOPIC),
        "setpoints": qualified(PRESSURE_SETPOINTS_TOPIC),
    }
    imu_topics = [qualified(t) for t in IMU_TOPICS]
    for relative in (JOINT_STATES_TOPIC, CHAMBER_PRESSURES_TOPIC, PRESSURE_SETPOINTS_TOPIC, *IMU_TOPICS):
        latched = relative == PRESSURE_SETPOINTS_TOPIC
        offered = QosSpec(depth=1, durability="transient_local") if latched else QosSpec()
        recording.add_topic(qualified(relative), TOPIC_TYPES[relative], [offered])
    joint_cdr, pressure_cdr = JointStateCdr(), ChamberArrayCdr()
    imu_cdr = [ImuCdr(name) for name in IMU_NAMES]
    counts = dict.fromkeys([*topics.values(), *imu_topics], 0)
    written = 0
    pending = list(script)
    start_s = hand.now_s
    while hand.now_s - start_s < seconds:
        while pending and hand.now_s - start_s >= pending[0][0]:
            hand.command(pending.pop(0)[1])
        hand.run(0.01)
        for sample in hand.samples[written:]:
            log_ns = sample.stamp_ns + 300_000  # as if received 0.3 ms after the frame was read
            if sample.index % every["joints"] == 0:
                recording.write(
                    topics["joints"], joint_cdr.encode(sample.stamp_ns, sample.angle_rad, sample.velocity_rad_s), log_ns
                )
                counts[topics["joints"]] += 1
            if sample.index % every["pressures"] == 0:
                recording.write(topics["pressures"], pressure_cdr.encode(sample.pressure_pa), log_ns)
                counts[topics["pressures"]] += 1
            if sample.index % every["imus"] == 0:
                for i, topic in enumerate(imu_topics):
                    recording.write(
                        topic, imu_cdr[i].encode(sample.stamp_ns, sample.accel_m_s2[i], sample.gyro_rad_s[i]), log_ns
                    )
                    counts[topic] += 1
        written = len(hand.samples)
        for setpoints in hand.setpoints:
            recording.write(topics["setpoints"], pressure_cdr.encode(setpoints), round(hand.now_s * 1e9))
            counts[topics["setpoints"]] += 1
        hand.setpoints.clear()
    recording.close()
    assert not recording.failed, recording.failed
    return SessionRecording(path, seconds, script, counts)
