"""Reads sensor_msgs/Imu samples back from CDR bytes (as recorded), without rclpy.

Layout (XCDR1, little endian, after the 4-byte encapsulation header; alignment relative to it):
header.stamp (int32 sec, uint32 nanosec), header.frame_id (uint32 length incl. NUL, bytes), then
three blocks, 8-aligned, of a vector (orientation: 4 float64; angular_velocity, linear_acceleration:
3 float64) followed by its 9-float64 covariance.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np


class ImuDecodeError(ValueError):
    """Bytes that are not a little-endian CDR sensor_msgs/Imu."""


@dataclass(frozen=True)
class ImuSample:
    stamp_ns: int
    frame_id: str
    orientation_wxyz: np.ndarray | None  # None when the covariance marks it unknown
    angular_velocity_rad_s: np.ndarray
    linear_acceleration_m_s2: np.ndarray


def decode_imu(cdr: bytes) -> ImuSample:
    if len(cdr) < 12 or cdr[:2] != b"\x00\x01":
        raise ImuDecodeError("not little-endian CDR")
    body = memoryview(cdr)[4:]
    sec, nanosec, length = struct.unpack_from("<iII", body, 0)
    end = 12 + length
    if length == 0 or end > len(body):
        raise ImuDecodeError("frame_id runs past the end")
    frame_id = bytes(body[12 : end - 1]).decode("utf-8", errors="replace")
    offset = (end + 7) & ~7
    count = 4 + 9 + 3 + 9 + 3 + 9
    if offset + 8 * count > len(body):
        raise ImuDecodeError(f"{len(cdr)} bytes are too few for an Imu")
    values = np.frombuffer(body, "<f8", count, offset)
    x, y, z, w = values[:4]
    known = values[4] != -1.0
    return ImuSample(
        stamp_ns=sec * 1_000_000_000 + nanosec,
        frame_id=frame_id,
        orientation_wxyz=np.array([w, x, y, z]) if known else None,
        angular_velocity_rad_s=values[13:16].copy(),
        linear_acceleration_m_s2=values[25:28].copy(),
    )
