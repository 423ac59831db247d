"""The 13 IMU topics of a recording as time series, for calibration and analysis."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from osor_msgs_py.cdr import ImuDecodeError, decode_imu
from osor_msgs_py.layout import IMU_NAMES, NUM_IMUS
from osor_msgs_py.names import DEFAULT_NAMESPACE, IMU_TOPICS, qualified

from .summary import RecordingReadError


@dataclass(frozen=True)
class ImuSeries:
    """Samples grouped by telemetry frame (one header stamp for all 13 IMUs of a frame)."""

    time_s: np.ndarray  # (T,) from the first frame
    accel_m_s2: np.ndarray  # (T, 13, 3) sensor frames; NaN where an IMU's message is missing
    gyro_rad_s: np.ndarray  # (T, 13, 3)
    valid: np.ndarray  # (T, 13) the IMU's message is present in the frame


def read_imu_series(path: Path, namespace: str = DEFAULT_NAMESPACE) -> ImuSeries:
    """Every ``<namespace>/imu/<name>`` message of an MCAP file; a bad record is an error naming the file."""
    frames: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    index = {name: i for i, name in enumerate(IMU_NAMES)}
    try:
        with path.open("rb") as stream:
            for _, channel, message in make_reader(stream).iter_messages(
                topics=[qualified(t, namespace) for t in IMU_TOPICS]
            ):
                sample = decode_imu(message.data)
                accel, gyro, present = frames.setdefault(
                    sample.stamp_ns,
                    (np.full((NUM_IMUS, 3), np.nan), np.full((NUM_IMUS, 3), np.nan), np.zeros(NUM_IMUS, bool)),
                )
                i = index[channel.topic.rsplit("/", 1)[-1]]
                accel[i], gyro[i], present[i] = sample.linear_acceleration_m_s2, sample.angular_velocity_rad_s, True
    except (OSError, McapError, ValueError, EOFError, ImuDecodeError) as error:
        raise RecordingReadError(f"{path}: not a readable MCAP file: {error}") from None
    stamps = np.array(sorted(frames), dtype=np.int64)
    if stamps.size == 0:
        return ImuSeries(
            np.zeros(0), np.zeros((0, NUM_IMUS, 3)), np.zeros((0, NUM_IMUS, 3)), np.zeros((0, NUM_IMUS), bool)
        )
    accel, gyro, valid = (np.array([frames[s][k] for s in stamps]) for k in range(3))
    return ImuSeries((stamps - stamps[0]) * 1e-9, accel, gyro, valid)
