"""Recorded messages decoded a channel at a time, as numpy arrays (no per-message Python).

The driver's messages have a fixed layout: within a channel only the stamp and the numbers change
(``osor_msgs_py.cdr`` writes them so). A channel's first message is parsed field by field to find
where its stamp and numbers lie; every message whose other bytes (lengths, names, frame id) equal
the first's is then read with one strided view per field. Messages that differ (another publisher,
names in another order) are parsed one by one, so any valid CDR is read right, only slower.

CDR as in ``osor_msgs_py.cdr``: XCDR1 little endian after a 4-byte encapsulation header, alignment
relative to the byte after it, strings as u32 length (with the NUL) + bytes, sequences as u32
count + elements aligned to their size.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .channels import ChannelMessages

_ENCAPSULATION = 4
_LITTLE_ENDIAN = (0x00, 0x01)  # CDR_LE encapsulation id


class DecodeError(ValueError):
    """Bytes that are not the message type they are said to be."""


class _Cursor:
    """Walks one CDR message, recording where fields lie (offsets from the message's start)."""

    def __init__(self, data: bytes) -> None:
        if len(data) < _ENCAPSULATION or tuple(data[:2]) != _LITTLE_ENDIAN:
            raise DecodeError("not little-endian CDR")
        self.data = data
        self.position = _ENCAPSULATION

    def _align(self, size: int) -> None:
        self.position += -(self.position - _ENCAPSULATION) % size

    def _take(self, size: int) -> int:
        start = self.position
        self.position += size
        if self.position > len(self.data):
            raise DecodeError(f"{len(self.data)} bytes end inside a field")
        return start

    def uint32(self) -> int:
        self._align(4)
        return struct.unpack_from("<I", self.data, self._take(4))[0]

    def string(self) -> str:
        length = self.uint32()
        start = self._take(length)
        if length == 0 or self.data[start + length - 1] != 0:
            raise DecodeError("a string without its terminating NUL")
        return self.data[start : start + length - 1].decode("utf-8", "replace")

    def stamp(self) -> int:
        """builtin_interfaces/Time: its offset."""
        self._align(4)
        return self._take(8)

    def doubles(self, count: int) -> int:
        """``count`` float64 (a fixed array): their offset."""
        if count:
            self._align(8)
        return self._take(8 * count)

    def double_sequence(self) -> tuple[int, int]:
        count = self.uint32()
        return self.doubles(count), count


@dataclass(frozen=True)
class _Field:
    offset: int
    count: int  # float64 values, or 0 for a stamp (two u32 words)


def _stamps_ns(rows: np.ndarray, offset: int) -> np.ndarray:
    words = np.ascontiguousarray(rows[:, offset : offset + 8]).view("<u4")
    return words[:, 0].astype(np.int32).astype(np.int64) * 1_000_000_000 + words[:, 1]


def _doubles(rows: np.ndarray, field: _Field) -> np.ndarray:
    return np.ascontiguousarray(rows[:, field.offset : field.offset + 8 * field.count]).view("<f8")


def _fixed_rows(rows: np.ndarray, variable: list[tuple[int, int]]) -> np.ndarray:
    """Which rows equal the first outside the ``variable`` byte ranges (where the layout holds).

    Compared 8 bytes at a time: the rows padded to whole words, the variable bytes masked out."""
    width = rows.shape[1]
    words = -(-width // 8)
    padded = np.zeros((rows.shape[0], words * 8), dtype=np.uint8)
    padded[:, :width] = rows
    keep = np.full(words * 8, 0xFF, dtype=np.uint8)
    keep[width:] = 0
    for start, end in variable:
        keep[start:end] = 0
    as_words, keep_words = padded.view("<u8"), keep.view("<u8")
    return ~((as_words ^ as_words[0]) & keep_words).any(axis=1)


# --- sensor_msgs/msg/JointState -------------------------------------------------------------------


@dataclass(frozen=True)
class JointStates:
    stamp_ns: np.ndarray  # (n,) header stamps
    names: tuple[str, ...]
    position: np.ndarray  # (n, joints); NaN where a message lacks the joint
    velocity: np.ndarray  # (n, joints); NaN where a message has no velocities


def _joint_state_layout(data: bytes) -> tuple[int, tuple[str, ...], _Field, _Field]:
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    cursor.string()  # frame_id
    names = tuple(cursor.string() for _ in range(cursor.uint32()))
    position = _Field(*cursor.double_sequence())
    velocity = _Field(*cursor.double_sequence())
    cursor.double_sequence()  # effort
    return stamp, names, position, velocity


def decode_joint_states(channel: ChannelMessages) -> JointStates:
    """Every JointState of a channel, joints in the order of its first message."""
    messages = channel.rows if channel.rows is not None else channel.payloads
    n = len(channel)
    if n == 0:
        return JointStates(np.zeros(0, np.int64), (), np.zeros((0, 0)), np.zeros((0, 0)))
    first = bytes(messages[0])
    stamp, names, position, velocity = _joint_state_layout(first)
    stamps = np.zeros(n, np.int64)
    positions = np.full((n, len(names)), np.nan)
    velocities = np.full((n, len(names)), np.nan)
    slow = np.ones(n, dtype=bool)
    if channel.rows is not None and position.count == len(names):
        variable = [(stamp, stamp + 8), (position.offset, position.offset + 8 * position.count)]
        if velocity.count == len(names):
            variable.append((velocity.offset, velocity.offset + 8 * velocity.count))
        fast = _fixed_rows(channel.rows, variable)
        rows = channel.rows[fast]
        stamps[fast] = _stamps_ns(rows, stamp)
        positions[fast] = _doubles(rows, position)
        if velocity.count == len(names):
            velocities[fast] = _doubles(rows, velocity)
        slow = ~fast
    column = {name: i for i, name in enumerate(names)}
    for k in np.flatnonzero(slow):
        data = bytes(messages[k])
        stamp_k, names_k, position_k, velocity_k = _joint_state_layout(data)
        stamps[k] = _stamps_ns(np.frombuffer(data, np.uint8)[None], stamp_k)[0]
        values = np.frombuffer(data, "<f8", position_k.count, position_k.offset)
        rates = np.frombuffer(data, "<f8", velocity_k.count, velocity_k.offset)
        for j, name in enumerate(names_k):
            if name in column:
                positions[k, column[name]] = values[j] if j < values.size else np.nan
                velocities[k, column[name]] = rates[j] if j < rates.size else np.nan
    return JointStates(stamps, names, positions, velocities)


# --- std_msgs/msg/Float64MultiArray ---------------------------------------------------------------


def _array_layout(data: bytes) -> tuple[int, _Field]:
    cursor = _Cursor(data)
    for _ in range(cursor.uint32()):  # layout.dim: label, size, stride
        cursor.string()
        cursor.uint32()
        cursor.uint32()
    cursor.uint32()  # data_offset
    field = _Field(*cursor.double_sequence())
    return field.count, field


def decode_arrays(channel: ChannelMessages) -> np.ndarray:
    """(n, k) values of a Float64MultiArray channel; DecodeError if the messages' sizes differ."""
    messages = channel.rows if channel.rows is not None else channel.payloads
    if len(channel) == 0:
        return np.zeros((0, 0))
    count, field = _array_layout(bytes(messages[0]))
    out = np.full((len(channel), count), np.nan)
    slow = np.ones(len(channel), dtype=bool)
    if channel.rows is not None:
        fast = _fixed_rows(channel.rows, [(field.offset, field.offset + 8 * count)])
        out[fast] = _doubles(channel.rows[fast], field)
        slow = ~fast
    for k in np.flatnonzero(slow):
        data = bytes(messages[k])
        count_k, field_k = _array_layout(data)
        if count_k != count:
            raise DecodeError(f"{channel.topic}: message {k} has {count_k} values, the first {count}")
        out[k] = np.frombuffer(data, "<f8", count, field_k.offset)
    return out


# --- sensor_msgs/msg/Imu ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ImuMessages:
    stamp_ns: np.ndarray  # (n,)
    orientation_xyzw: np.ndarray  # (n, 4)
    angular_velocity_rad_s: np.ndarray  # (n, 3)
    linear_acceleration_m_s2: np.ndarray  # (n, 3)


def _imu_layout(data: bytes) -> tuple[int, _Field, _Field, _Field]:
    cursor = _Cursor(data)
    stamp = cursor.stamp()
    cursor.string()  # frame_id
    orientation = _Field(cursor.doubles(4), 4)
    cursor.doubles(9)
    angular_velocity = _Field(cursor.doubles(3), 3)
    cursor.doubles(9)
    linear_acceleration = _Field(cursor.doubles(3), 3)
    cursor.doubles(9)
    return stamp, orientation, angular_velocity, linear_acceleration


def decode_imus(channel: ChannelMessages) -> ImuMessages:
    """Every Imu of a channel (covariances are not read)."""
    n = len(channel)
    out = ImuMessages(np.zeros(n, np.int64), np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 3)))
    if n == 0:
        return out
    messages = channel.rows if channel.rows is not None else channel.payloads
    stamp, *fields = _imu_layout(bytes(messages[0]))
    targets = (out.orientation_xyzw, out.angular_velocity_rad_s, out.linear_acceleration_m_s2)
    slow = np.ones(n, dtype=bool)
    if channel.rows is not None:
        fast = _fixed_rows(channel.rows, [(stamp, stamp + 8), *((f.offset, f.offset + 8 * f.count) for f in fields)])
        rows = channel.rows[fast]
        out.stamp_ns[fast] = _stamps_ns(rows, stamp)
        for target, field in zip(targets, fields, strict=True):
            target[fast] = _doubles(rows, field)
        slow = ~fast
    for k in np.flatnonzero(slow):
        data = bytes(messages[k])
        stamp_k, *fields_k = _imu_layout(data)
        out.stamp_ns[k] = _stamps_ns(np.frombuffer(data, np.uint8)[None], stamp_k)[0]
        for target, field in zip(targets, fields_k, strict=True):
            target[k] = np.frombuffer(data, "<f8", field.count, field.offset)
    return out
