"""The driver's messages as CDR bytes, from templates patched in place, and Imu read back (no rclpy).

Why: at 1 kHz telemetry the driver publishes ~1000 messages a second, and rclpy's per-message work
(building the Python message, converting every field to C, the 12 joint names among them) cost
several times what publishing serialized bytes does (``Publisher.publish`` takes ``bytes``). These
messages have a fixed layout: everything but the stamp and the numbers is fixed at start-up, so a
template is written once and each message patches its stamp and values at known offsets.

Format: XCDR1 little endian (encapsulation header 00 01 00 00); alignment is relative to the byte
after that header; strings are a uint32 length including the NUL, then the bytes and the NUL;
sequences a uint32 count, then the elements, each aligned to its size. No trailing padding, which
strict readers (rosbags) reject. The tests check every template against rclpy's own serializer.
A recorded Imu is read back with :func:`decode_imu` (calibration and analysis of recordings).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .layout import CHAMBER_DIMENSION_LABEL, CHAMBER_NAMES, JOINT_NAMES
from .names import HAND_FRAME

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
_STAMP = struct.Struct("<iI")


class _TemplateWriter:
    """Appends CDR fields to a body and remembers where the patched ones start (offsets in the message)."""

    def __init__(self) -> None:
        self.body = bytearray()

    def _align(self, size: int) -> None:
        self.body += bytes(-len(self.body) % size)

    def offset(self) -> int:
        return len(ENCAPSULATION) + len(self.body)

    def uint32(self, value: int) -> None:
        self._align(4)
        self.body += struct.pack("<I", value)

    def string(self, text: str) -> None:
        data = text.encode("utf-8") + b"\x00"
        self.uint32(len(data))
        self.body += data

    def stamp(self) -> int:
        """builtin_interfaces/Time; returns its offset."""
        self._align(4)
        start = self.offset()
        self.body += bytes(_STAMP.size)
        return start

    def doubles(self, values: np.ndarray | list[float]) -> int:
        """A fixed array of float64 (no count); returns its offset."""
        values = np.asarray(values, dtype="<f8")
        if values.size:
            self._align(8)
        start = self.offset()
        self.body += values.tobytes()
        return start

    def double_sequence(self, count: int) -> int:
        """sequence<float64> of ``count`` zeros; returns the offset of its elements."""
        self.uint32(count)
        return self.doubles(np.zeros(count))

    def message(self) -> bytearray:
        return bytearray(ENCAPSULATION + self.body)


def _put_stamp(buffer: bytearray, offset: int, stamp_ns: int) -> None:
    _STAMP.pack_into(buffer, offset, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)


def _put_doubles(buffer: bytearray, offset: int, values: np.ndarray) -> None:
    data = np.ascontiguousarray(values, dtype="<f8").data.cast("B")
    buffer[offset : offset + len(data)] = data


class JointStateCdr:
    """sensor_msgs/JointState of the 12 joints in contract order (frame palm_base, no effort)."""

    def __init__(self) -> None:
        writer = _TemplateWriter()
        self._stamp = writer.stamp()
        writer.string(HAND_FRAME)
        writer.uint32(len(JOINT_NAMES))
        for name in JOINT_NAMES:
            writer.string(name)
        self._position = writer.double_sequence(len(JOINT_NAMES))
        self._velocity = writer.double_sequence(len(JOINT_NAMES))
        writer.uint32(0)  # effort: none
        self._template = writer.message()

    def encode(self, stamp_ns: int, position_rad: np.ndarray, velocity_rad_s: np.ndarray) -> bytes:
        buffer = self._template.copy()
        _put_stamp(buffer, self._stamp, stamp_ns)
        _put_doubles(buffer, self._position, position_rad)
        _put_doubles(buffer, self._velocity, velocity_rad_s)
        return bytes(buffer)


class ChamberArrayCdr:
    """std_msgs/Float64MultiArray of 12 chamber values with the one-dimensional 'chamber' layout."""

    def __init__(self) -> None:
        writer = _TemplateWriter()
        writer.uint32(1)  # layout.dim: one dimension
        writer.string(CHAMBER_DIMENSION_LABEL)
        writer.uint32(len(CHAMBER_NAMES))  # size
        writer.uint32(len(CHAMBER_NAMES))  # stride
        writer.uint32(0)  # layout.data_offset
        self._data = writer.double_sequence(len(CHAMBER_NAMES))
        self._template = writer.message()

    def encode(self, values: np.ndarray) -> bytes:
        buffer = self._template.copy()
        _put_doubles(buffer, self._data, values)
        return bytes(buffer)


class ImuCdr:
    """sensor_msgs/Imu of one IMU (frame_id = its name); covariances zero ("unknown" per REP 145:
    orientation_covariance[0] = -1 when no orientation is given)."""

    def __init__(self, frame_id: str) -> None:
        writer = _TemplateWriter()
        self._stamp = writer.stamp()
        writer.string(frame_id)
        self._orientation = writer.doubles(np.zeros(4))  # x, y, z, w
        writer.doubles(np.zeros(9))  # orientation covariance: its first entry is written with the orientation
        self._angular_velocity = writer.doubles(np.zeros(3))
        writer.doubles(np.zeros(9))
        self._linear_acceleration = writer.doubles(np.zeros(3))
        writer.doubles(np.zeros(9))
        self._template = writer.message()
        self._unknown = np.array([0.0, 0.0, 0.0, 1.0, -1.0])  # identity xyzw (the default), covariance[0]

    def encode(
        self,
        stamp_ns: int,
        linear_acceleration_m_s2: np.ndarray,
        angular_velocity_rad_s: np.ndarray,
        orientation_wxyz: np.ndarray | None = None,
    ) -> bytes:
        buffer = self._template.copy()
        _put_stamp(buffer, self._stamp, stamp_ns)
        if orientation_wxyz is None:
            _put_doubles(buffer, self._orientation, self._unknown)  # covariance[0] follows w
        else:
            w, x, y, z = orientation_wxyz
            _put_doubles(buffer, self._orientation, np.array([x, y, z, w]))
        _put_doubles(buffer, self._angular_velocity, angular_velocity_rad_s)
        _put_doubles(buffer, self._linear_acceleration, linear_acceleration_m_s2)
        return bytes(buffer)


class ImuDecodeError(ValueError):
    """Bytes that are not a little-endian CDR sensor_msgs/Imu."""


@dataclass(frozen=True)
class ImuSample:
    stamp_ns: int
    frame_id: str
    orientation_wxyz: np.ndarray | None  # None when the covariance marks it unknown
    angular_velocity_rad_s: np.ndarray
    linear_acceleration_m_s2: np.ndarray


#: After the header: orientation (4), its covariance (9), angular velocity (3), its covariance (9),
#: linear acceleration (3), its covariance (9), all float64 from the first 8-aligned offset.
_IMU_DOUBLES = 4 + 9 + 3 + 9 + 3 + 9


def decode_imu(cdr: bytes) -> ImuSample:
    """One sensor_msgs/Imu from CDR bytes (any frame_id); raises ImuDecodeError for anything else."""
    if len(cdr) < 12 or cdr[:2] != ENCAPSULATION[:2]:
        raise ImuDecodeError("not little-endian CDR")
    body = memoryview(cdr)[len(ENCAPSULATION) :]
    sec, nanosec, length = struct.unpack_from("<iII", body, 0)
    end = 12 + length
    if length == 0 or end > len(body):
        raise ImuDecodeError("frame_id runs past the end")
    frame_id = bytes(body[12 : end - 1]).decode("utf-8", errors="replace")
    offset = (end + 7) & ~7
    if offset + 8 * _IMU_DOUBLES > len(body):
        raise ImuDecodeError(f"{len(cdr)} bytes are too few for an Imu")
    values = np.frombuffer(body, "<f8", _IMU_DOUBLES, offset)
    x, y, z, w = values[:4]
    known = values[4] != -1.0
    return ImuSample(
        stamp_ns=sec * 1_000_000_000 + nanosec,
        frame_id=frame_id,
        orientation_wxyz=np.array([w, x, y, z]) if known else None,
        angular_velocity_rad_s=values[13:16].copy(),
        linear_acceleration_m_s2=values[25:28].copy(),
    )
