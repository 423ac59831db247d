"""The hand's series in a recording: joint angles, chamber pressures, setpoints, IMU frames.

Only the channels asked for are read (``osor_record.channels``) and decoded a channel at a time
(``osor_record.decode``). Every series is on one time axis: seconds of log time (when the recorder
received the message) from the recording's first message, so that topics with and without a
header line up; the IMU frames keep their header stamps too, for the estimator.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_msgs_py.layout import JOINT_NAMES, NUM_CHAMBERS, NUM_IMUS
from osor_msgs_py.names import (
    CHAMBER_PRESSURES_TOPIC,
    IMU_TOPICS,
    JOINT_STATES_TOPIC,
    PRESSURE_SETPOINTS_TOPIC,
    qualified,
)
from osor_record.channels import ChannelMessages, Progress, read_channels
from osor_record.decode import DecodeError, decode_arrays, decode_imus, decode_joint_states
from osor_record.scan import RecordingReadError


@dataclass(frozen=True)
class Series:
    """Samples of one quantity: times (s, log time from the recording's start) and values."""

    time_s: np.ndarray  # (n,)
    values: np.ndarray  # (n, 12)

    def __len__(self) -> int:
        return int(self.time_s.size)

    def at(self, time_s: np.ndarray) -> np.ndarray:
        """Linear interpolation at ``time_s`` (NaN outside the samples' span)."""
        out = np.full((len(time_s), self.values.shape[1]), np.nan)
        if len(self) == 0:
            return out
        for column in range(self.values.shape[1]):  # 12 columns: np.interp is per column
            out[:, column] = np.interp(time_s, self.time_s, self.values[:, column], left=np.nan, right=np.nan)
        return out

    def held_at(self, time_s: np.ndarray) -> np.ndarray:
        """The last sample at or before each of ``time_s`` (NaN before the first): for setpoints."""
        index = np.searchsorted(self.time_s, time_s, side="right") - 1
        out = self.values[np.maximum(index, 0)].astype(float)
        out[index < 0] = np.nan
        return out


@dataclass(frozen=True)
class ImuFrames:
    """The 13 IMUs, grouped by telemetry frame (one header stamp for all IMUs of a frame)."""

    stamp_ns: np.ndarray  # (T,)
    accel_m_s2: np.ndarray  # (T, 13, 3) sensor frames; NaN where an IMU's message is missing
    gyro_rad_s: np.ndarray  # (T, 13, 3)
    valid: np.ndarray  # (T, 13)

    @property
    def time_s(self) -> np.ndarray:
        return (self.stamp_ns - self.stamp_ns[0]) * 1e-9 if self.stamp_ns.size else np.zeros(0)


@dataclass(frozen=True)
class RecordedHand:
    """What an analysis reads of a recording; a series is empty when its topic was not recorded."""

    path: Path
    start_ns: int  # log time of the first message read: time 0 of every series
    angle_rad: Series  # joint_states positions, contract joint order
    angle_stamp_ns: np.ndarray  # their header stamps (the telemetry frames' times)
    pressure_pa: Series  # chamber_pressures
    setpoint_pa: Series  # pressure_setpoints
    imu: ImuFrames | None


def _empty() -> Series:
    return Series(np.zeros(0), np.zeros((0, NUM_CHAMBERS)))


def read_recorded_hand(
    path: Path,
    namespace: str,
    *,
    pressures: bool = True,
    imu_topics: tuple[str, ...] = (),
    progress: Progress | None = None,
) -> RecordedHand:
    """Read the joint states, the pressures and setpoints (``pressures``), and the IMU frames of
    ``imu_topics`` (absolute names; the other IMUs' samples are missing from the frames)."""
    names = {
        "joints": qualified(JOINT_STATES_TOPIC, namespace),
        "pressures": qualified(CHAMBER_PRESSURES_TOPIC, namespace),
        "setpoints": qualified(PRESSURE_SETPOINTS_TOPIC, namespace),
    }
    wanted = [names["joints"]] + ([names["pressures"], names["setpoints"]] if pressures else [])
    channels = read_channels(path, wanted + list(imu_topics), progress)
    present = [c.log_time_ns[0] for c in channels.values() if len(c)]
    start_ns = int(min(present)) if present else 0
    try:
        angle, stamps = _joint_angles(channels.get(names["joints"]), start_ns)
        pressure = _arrays(channels.get(names["pressures"]), start_ns)
        setpoint = _arrays(channels.get(names["setpoints"]), start_ns)
        every_imu = [qualified(topic, namespace) for topic in IMU_TOPICS]
        frames = _imu_frames([channels.get(t) if t in imu_topics else None for t in every_imu]) if imu_topics else None
    except DecodeError as error:
        raise RecordingReadError(f"{path}: {error}") from None
    return RecordedHand(path, start_ns, angle, stamps, pressure, setpoint, frames)


def read_recorded_imus(path: Path, namespace: str) -> ImuFrames:
    """Every frame of the recording's 13 IMU topics under ``namespace`` (for re-estimating the
    angles or calibrating the frames from them)."""
    imu_topics = tuple(qualified(topic, namespace) for topic in IMU_TOPICS)
    frames = read_recorded_hand(path, namespace, pressures=False, imu_topics=imu_topics).imu
    assert frames is not None  # asked for IMU topics, a RecordedHand has IMU frames
    return frames


def _joint_angles(channel: ChannelMessages | None, start_ns: int) -> tuple[Series, np.ndarray]:
    if channel is None or len(channel) == 0:
        return _empty(), np.zeros(0, np.int64)
    states = decode_joint_states(channel)
    column = {name: i for i, name in enumerate(states.names)}
    angle = np.full((len(channel), len(JOINT_NAMES)), np.nan)
    for j, name in enumerate(JOINT_NAMES):
        if name in column:
            angle[:, j] = states.position[:, column[name]]
    return Series((channel.log_time_ns - start_ns) * 1e-9, angle), states.stamp_ns


def _arrays(channel: ChannelMessages | None, start_ns: int) -> Series:
    if channel is None or len(channel) == 0:
        return _empty()
    values = decode_arrays(channel)
    if values.shape[1] != NUM_CHAMBERS:
        raise DecodeError(f"{channel.topic} holds {values.shape[1]} values per message, not {NUM_CHAMBERS}")
    return Series((channel.log_time_ns - start_ns) * 1e-9, values)


def _imu_frames(channels: list[ChannelMessages | None]) -> ImuFrames:
    decoded = [decode_imus(c) if c is not None else None for c in channels]
    stamps = np.unique(np.concatenate([d.stamp_ns for d in decoded if d is not None] or [np.zeros(0, np.int64)]))
    shape = (stamps.size, NUM_IMUS, 3)
    accel, gyro = np.full(shape, np.nan), np.full(shape, np.nan)
    valid = np.zeros((stamps.size, NUM_IMUS), dtype=bool)
    for i, messages in enumerate(decoded):
        if messages is None or messages.stamp_ns.size == 0:
            continue
        row = np.searchsorted(stamps, messages.stamp_ns)
        accel[row, i] = messages.linear_acceleration_m_s2
        gyro[row, i] = messages.angular_velocity_rad_s
        valid[row, i] = True
    return ImuFrames(stamps, accel, gyro, valid)
