"""Protocol v1 messages: typed dataclasses and their payload codecs.

Host -> controller types are 0x01..0x7F, controller -> host types 0x80..0xFF. Quantities on the wire
are integers (pressures in Pa or 10 Pa, IMU samples as int16 counts of a declared full scale);
the dataclasses carry SI floats. Telemetry is decoded with one numpy structured view, not a loop
over fields.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum, IntFlag

import numpy as np

from .errors import MessageError

PROTOCOL_VERSION = 1
STANDARD_GRAVITY_M_S2 = 9.80665
TELEMETRY_PRESSURE_LSB_PA = 10.0
QUATERNION_LSB = 1.0 / 32767.0  # quaternion components of IMUs that fuse on board
IMU_AXES = 6  # accel xyz, gyro xyz (or quaternion wxyz + 2 zero words)
#: The controller flags OVERPRESSURE when a chamber reads this far above its maximum pressure: a
#: margin over the operating limit for regulation ripple and sensor noise, as pressure regulators
#: have. Holding a setpoint at the maximum never reaches it.
OVERPRESSURE_MARGIN_PA = 10_000.0


class MsgType(IntEnum):
    """Message type byte."""

    HELLO = 0x01
    SETPOINTS = 0x10
    VENT = 0x11
    VALVE_OVERRIDE = 0x12
    HEARTBEAT = 0x13
    CLEAR_FAULTS = 0x14
    IDLE_TELEMETRY = 0x15
    HELLO_ACK = 0x81
    TELEMETRY = 0x90
    STATUS = 0x91
    NACK = 0x92


class StatusFlag(IntFlag):
    """Bits of the telemetry status word."""

    SESSION_ACTIVE = 1 << 0  # a host said HELLO; telemetry streams
    WATCHDOG_VENTED = 1 << 1  # no heartbeat within the timeout: all chambers vented, latched
    VENTING = 1 << 2  # at least one channel is venting
    OVERPRESSURE = 1 << 3  # a chamber read above its maximum + OVERPRESSURE_MARGIN_PA
    IMU_FAULT = 1 << 4  # at least one IMU sample in this frame is invalid
    IDLE = 1 << 5  # the hand is at rest: telemetry streams at the idle rate (IDLE_TELEMETRY)


class ValveMode(IntEnum):
    """Per-channel valve override; REGULATE is normal closed-loop operation."""

    REGULATE = 0
    HOLD = 1  # both valves closed
    FILL = 2  # fill valve open (still closed at the maximum pressure)
    EXHAUST = 3  # exhaust valve open (still closed at the minimum pressure)


class NackReason(IntEnum):
    """Why the controller rejected a host message."""

    UNKNOWN_TYPE = 1
    BAD_LENGTH = 2
    OUT_OF_RANGE = 3
    NO_SESSION = 4
    LATCHED = 5  # a watchdog vent is latched: send CLEAR_FAULTS (or HELLO) first


# ---- host -> controller ------------------------------------------------------------------------


@dataclass(frozen=True)
class Hello:
    """Opens a session; the controller answers HELLO_ACK and starts streaming telemetry."""

    protocol_version: int = PROTOCOL_VERSION


@dataclass(frozen=True)
class Setpoints:
    """Pressure setpoint per channel, gauge Pa (sent as int32 Pa)."""

    pressure_pa: np.ndarray


@dataclass(frozen=True)
class Vent:
    """Vent the channels in ``channel_mask`` (bit i = channel i) to 0 Pa gauge."""

    channel_mask: int


@dataclass(frozen=True)
class ValveOverride:
    """One ValveMode per channel."""

    modes: tuple[ValveMode, ...]


@dataclass(frozen=True)
class Heartbeat:
    """Keeps the controller's watchdog from venting the hand."""


@dataclass(frozen=True)
class ClearFaults:
    """Releases a latched watchdog vent so setpoints are obeyed again."""


@dataclass(frozen=True)
class IdleTelemetry:
    """While the hand has been at rest for ``after_ms``, stream telemetry at ``rate_hz`` (0: never
    lower the rate, the session's default); any command that changes a setpoint, a valve opening or
    motion returns to the full rate at once."""

    rate_hz: int
    after_ms: int


# ---- controller -> host ------------------------------------------------------------------------


@dataclass(frozen=True)
class HelloAck:
    """The controller's identity and the scales of its telemetry."""

    protocol_version: int
    firmware_version: int
    num_channels: int
    num_imus: int
    quaternion_imu_mask: int  # bit i set: IMU i sends a fused quaternion instead of raw samples
    telemetry_rate_hz: int
    accel_range_g: int
    gyro_range_dps: int
    min_pressure_pa: int
    max_pressure_pa: int
    watchdog_timeout_ms: int


@dataclass(frozen=True)
class Telemetry:
    """One telemetry sample, SI units; arrays in contract order."""

    device_time_us: int  # wraps at 2**32
    status: StatusFlag
    imu_valid: np.ndarray  # bool (num_imus,)
    pressure_pa: np.ndarray  # float (num_channels,), gauge
    fill_open: np.ndarray  # bool (num_channels,)
    exhaust_open: np.ndarray  # bool (num_channels,)
    imu_raw: np.ndarray  # int16 (num_imus, 6) counts, scaled by TelemetryScale


@dataclass(frozen=True)
class TelemetryPayload:
    """A telemetry payload of the right length, not decoded yet (``Codec.decode_lazily``).

    A driver decodes these in batches with ``Codec.decode_telemetry_batch``: numpy's per-call cost
    dominates at one 200-byte frame, so n frames cost about what one does."""

    payload: bytes


@dataclass(frozen=True)
class TelemetryBatch:
    """Consecutive telemetry samples, SI units: one row per sample, columns in contract order."""

    device_time_us: np.ndarray  # int64 (n,), wraps at 2**32
    status: np.ndarray  # int64 (n,) of StatusFlag bits
    imu_valid: np.ndarray  # bool (n, num_imus)
    pressure_pa: np.ndarray  # float (n, num_channels), gauge
    fill_open: np.ndarray  # bool (n, num_channels)
    exhaust_open: np.ndarray  # bool (n, num_channels)
    imu_raw: np.ndarray  # int16 (n, num_imus, 6) counts, scaled by TelemetryScale

    def __len__(self) -> int:
        return len(self.device_time_us)

    def status_any(self) -> StatusFlag:
        """Every status bit set in any of the samples."""
        return StatusFlag(int(np.bitwise_or.reduce(self.status)))


@dataclass(frozen=True)
class Status:
    """Slow (10 Hz) controller health report."""

    fault_flags: int
    watchdog_trips: int
    rx_frames_ok: int
    rx_crc_errors: int
    rx_framing_errors: int
    tx_frames_dropped: int
    uptime_ms: int


@dataclass(frozen=True)
class Nack:
    """A host message the controller rejected, and why."""

    rejected_seq: int
    rejected_type: int
    reason: NackReason


Message = (
    Hello
    | Setpoints
    | Vent
    | ValveOverride
    | Heartbeat
    | ClearFaults
    | IdleTelemetry
    | HelloAck
    | Telemetry
    | Status
    | Nack
)

_HELLO = struct.Struct("<B")
_VENT = struct.Struct("<H")
_IDLE_TELEMETRY = struct.Struct("<HH")
_HELLO_ACK = struct.Struct("<BHBBHHBHiiH")
_STATUS = struct.Struct("<7I")
_NACK = struct.Struct("<HBB")
_TELEMETRY_HEADER = struct.Struct("<IHH")
_U32 = struct.Struct("<I")
_U16 = struct.Struct("<H")


def telemetry_dtype(num_channels: int, num_imus: int) -> np.dtype:
    """Structured dtype of a telemetry payload for the given counts."""
    return np.dtype(
        [
            ("device_time_us", "<u4"),
            ("status", "<u2"),
            ("imu_valid_mask", "<u2"),
            ("pressure_10pa", "<i2", (num_channels,)),
            ("valve_bits", "<u4"),
            ("imu", "<i2", (num_imus, IMU_AXES)),
        ]
    )


def _expect_length(msg_type: MsgType, payload: bytes, size: int) -> None:
    if len(payload) != size:
        raise MessageError(f"{msg_type.name} payload is {len(payload)} bytes, expected {size}")


class Codec:
    """Encodes and decodes payloads for a controller with ``num_channels`` and ``num_imus``."""

    def __init__(self, num_channels: int, num_imus: int) -> None:
        if not 1 <= num_channels <= 16:
            raise MessageError(f"num_channels {num_channels} outside 1..16 (valve bits are a 32-bit word)")
        if not 1 <= num_imus <= 16:
            raise MessageError(f"num_imus {num_imus} outside 1..16 (the valid mask is a 16-bit word)")
        self.num_channels = num_channels
        self.num_imus = num_imus
        self._setpoints = struct.Struct(f"<{num_channels}i")
        self._override = struct.Struct(f"<{num_channels}B")
        self._telemetry = telemetry_dtype(num_channels, num_imus)
        self._fill_bits = 2 * np.arange(num_channels, dtype=np.int64)
        self._exhaust_bits = self._fill_bits + 1
        self._imu_bits = np.arange(num_imus, dtype=np.int64)
        self._valves_offset = self._telemetry.fields["valve_bits"][1]
        self._imu_offset = self._telemetry.fields["imu"][1]

    # -- encoding --

    def encode(self, message: Message) -> tuple[MsgType, bytes]:
        """Message type and payload bytes of ``message``."""
        if isinstance(message, Hello):
            return MsgType.HELLO, _HELLO.pack(message.protocol_version)
        if isinstance(message, Setpoints):
            values = np.asarray(message.pressure_pa, dtype=np.float64)
            if values.shape != (self.num_channels,) or not np.all(np.isfinite(values)):
                raise MessageError(f"setpoints must be {self.num_channels} finite values, got {values!r}")
            return MsgType.SETPOINTS, self._setpoints.pack(*np.rint(values).astype(np.int64).tolist())
        if isinstance(message, Vent):
            return MsgType.VENT, _VENT.pack(message.channel_mask)
        if isinstance(message, ValveOverride):
            if len(message.modes) != self.num_channels:
                raise MessageError(f"valve override needs {self.num_channels} modes, got {len(message.modes)}")
            return MsgType.VALVE_OVERRIDE, self._override.pack(*(int(m) for m in message.modes))
        if isinstance(message, Heartbeat):
            return MsgType.HEARTBEAT, b""
        if isinstance(message, ClearFaults):
            return MsgType.CLEAR_FAULTS, b""
        if isinstance(message, IdleTelemetry):
            try:
                return MsgType.IDLE_TELEMETRY, _IDLE_TELEMETRY.pack(message.rate_hz, message.after_ms)
            except struct.error as error:
                raise MessageError(f"IDLE_TELEMETRY: {error}") from None
        if isinstance(message, HelloAck):
            return MsgType.HELLO_ACK, _HELLO_ACK.pack(
                message.protocol_version,
                message.firmware_version,
                message.num_channels,
                message.num_imus,
                message.quaternion_imu_mask,
                message.telemetry_rate_hz,
                message.accel_range_g,
                message.gyro_range_dps,
                message.min_pressure_pa,
                message.max_pressure_pa,
                message.watchdog_timeout_ms,
            )
        if isinstance(message, Telemetry):
            return MsgType.TELEMETRY, self._encode_telemetry(message)
        if isinstance(message, Status):
            return MsgType.STATUS, _STATUS.pack(
                message.fault_flags,
                message.watchdog_trips,
                message.rx_frames_ok,
                message.rx_crc_errors,
                message.rx_framing_errors,
                message.tx_frames_dropped,
                message.uptime_ms,
            )
        if isinstance(message, Nack):
            return MsgType.NACK, _NACK.pack(message.rejected_seq, message.rejected_type, int(message.reason))
        raise MessageError(f"cannot encode {type(message).__name__}")

    def _encode_telemetry(self, message: Telemetry) -> bytes:
        return self.encode_telemetry_batch(
            device_time_us=np.array([message.device_time_us]),
            status=np.array([int(message.status)]),
            imu_valid=np.asarray(message.imu_valid, bool)[None],
            pressure_pa=np.asarray(message.pressure_pa)[None],
            fill_open=np.asarray(message.fill_open, bool)[None],
            exhaust_open=np.asarray(message.exhaust_open, bool)[None],
            imu_raw=np.asarray(message.imu_raw)[None],
        )[0].tobytes()

    def encode_telemetry_batch(
        self,
        *,
        device_time_us: np.ndarray,
        status: np.ndarray,
        imu_valid: np.ndarray,
        pressure_pa: np.ndarray,
        fill_open: np.ndarray,
        exhaust_open: np.ndarray,
        imu_raw: np.ndarray,
    ) -> np.ndarray:
        """TELEMETRY payloads of T frames at once, as records (``[k].tobytes()`` is frame k's payload).

        Shapes: (T,) times (us) and status flags, (T, imus) valid, (T, channels) pressures and
        valves, (T, imus, 6) raw IMU counts."""
        records = np.zeros(len(device_time_us), dtype=self._telemetry)
        records["device_time_us"] = np.asarray(device_time_us, np.int64) % (1 << 32)
        records["status"] = status
        records["imu_valid_mask"] = np.sum(np.asarray(imu_valid, np.int64) << self._imu_bits, axis=1)
        pressure = np.rint(np.asarray(pressure_pa) / TELEMETRY_PRESSURE_LSB_PA)
        records["pressure_10pa"] = np.clip(pressure, -32768, 32767)
        bits = (np.asarray(fill_open, np.int64) << self._fill_bits) | (
            np.asarray(exhaust_open, np.int64) << self._exhaust_bits
        )
        records["valve_bits"] = np.bitwise_or.reduce(bits, axis=1)
        records["imu"] = imu_raw
        return records

    # -- decoding --

    def decode(self, msg_type: int, payload: bytes) -> Message:
        """The message of a checked frame; raises MessageError for unknown types or bad payloads."""
        try:
            kind = MsgType(msg_type)
        except ValueError:
            raise MessageError(f"unknown message type 0x{msg_type:02x}") from None
        if kind is MsgType.TELEMETRY:
            return self._decode_telemetry(payload)
        if kind is MsgType.HELLO:
            _expect_length(kind, payload, _HELLO.size)
            return Hello(*_HELLO.unpack(payload))
        if kind is MsgType.SETPOINTS:
            _expect_length(kind, payload, self._setpoints.size)
            return Setpoints(np.array(self._setpoints.unpack(payload), dtype=np.float64))
        if kind is MsgType.VENT:
            _expect_length(kind, payload, _VENT.size)
            return Vent(*_VENT.unpack(payload))
        if kind is MsgType.VALVE_OVERRIDE:
            _expect_length(kind, payload, self._override.size)
            try:
                return ValveOverride(tuple(ValveMode(m) for m in self._override.unpack(payload)))
            except ValueError as error:
                raise MessageError(f"VALVE_OVERRIDE: {error}") from None
        if kind is MsgType.HEARTBEAT:
            _expect_length(kind, payload, 0)
            return Heartbeat()
        if kind is MsgType.CLEAR_FAULTS:
            _expect_length(kind, payload, 0)
            return ClearFaults()
        if kind is MsgType.IDLE_TELEMETRY:
            _expect_length(kind, payload, _IDLE_TELEMETRY.size)
            return IdleTelemetry(*_IDLE_TELEMETRY.unpack(payload))
        if kind is MsgType.HELLO_ACK:
            _expect_length(kind, payload, _HELLO_ACK.size)
            return HelloAck(*_HELLO_ACK.unpack(payload))
        if kind is MsgType.STATUS:
            _expect_length(kind, payload, _STATUS.size)
            return Status(*_STATUS.unpack(payload))
        _expect_length(kind, payload, _NACK.size)
        seq, rejected, reason = _NACK.unpack(payload)
        try:
            return Nack(seq, rejected, NackReason(reason))
        except ValueError:
            raise MessageError(f"NACK with unknown reason {reason}") from None

    def decode_lazily(self, msg_type: int, payload: bytes) -> Message | TelemetryPayload:
        """As :meth:`decode`, but a telemetry payload is only length-checked, for batch decoding."""
        if msg_type == MsgType.TELEMETRY:
            _expect_length(MsgType.TELEMETRY, payload, self._telemetry.itemsize)
            return TelemetryPayload(payload)
        return self.decode(msg_type, payload)

    def telemetry_status(self, payload: bytes) -> int:
        """The status word of a length-checked telemetry payload, without decoding the rest."""
        return _U16.unpack_from(payload, _U32.size)[0]

    def decode_telemetry_batch(self, payloads: list[bytes]) -> TelemetryBatch:
        """Decode consecutive telemetry payloads (each of the right length) in one structured view."""
        record = np.frombuffer(b"".join(payloads), self._telemetry)
        valves = record["valve_bits"].astype(np.int64)[:, None]
        return TelemetryBatch(
            device_time_us=record["device_time_us"].astype(np.int64),
            status=record["status"].astype(np.int64),
            imu_valid=(record["imu_valid_mask"][:, None] >> self._imu_bits) & 1 == 1,
            pressure_pa=record["pressure_10pa"] * TELEMETRY_PRESSURE_LSB_PA,
            fill_open=(valves >> self._fill_bits) & 1 == 1,
            exhaust_open=(valves >> self._exhaust_bits) & 1 == 1,
            imu_raw=record["imu"],
        )

    def _decode_telemetry(self, payload: bytes) -> Telemetry:
        # struct for the scalars and zero-copy int16 views for the arrays: a structured numpy
        # record costs several times more per frame (bench/bench_telemetry_path.py).
        _expect_length(MsgType.TELEMETRY, payload, self._telemetry.itemsize)
        device_time_us, status, imu_valid_mask = _TELEMETRY_HEADER.unpack_from(payload)
        (valves,) = _U32.unpack_from(payload, self._valves_offset)
        pressure = np.frombuffer(payload, "<i2", self.num_channels, _TELEMETRY_HEADER.size)
        imu = np.frombuffer(payload, "<i2", self.num_imus * IMU_AXES, self._imu_offset)
        return Telemetry(
            device_time_us=device_time_us,
            status=StatusFlag(status),
            imu_valid=(imu_valid_mask >> self._imu_bits) & 1 == 1,
            pressure_pa=pressure * TELEMETRY_PRESSURE_LSB_PA,
            fill_open=(valves >> self._fill_bits) & 1 == 1,
            exhaust_open=(valves >> self._exhaust_bits) & 1 == 1,
            imu_raw=imu.reshape(self.num_imus, IMU_AXES),
        )


@dataclass(frozen=True)
class TelemetryScale:
    """Converts raw IMU counts to SI, from the controller's HELLO_ACK."""

    accel_lsb_m_s2: float
    gyro_lsb_rad_s: float

    @classmethod
    def for_ranges(cls, accel_range_g: int, gyro_range_dps: int) -> TelemetryScale:
        """int16 counts of the given full scales (LSB = range / 32768)."""
        return cls(accel_range_g * STANDARD_GRAVITY_M_S2 / 32768.0, float(np.deg2rad(gyro_range_dps)) / 32768.0)

    @classmethod
    def from_hello(cls, ack: HelloAck) -> TelemetryScale:
        return cls.for_ranges(ack.accel_range_g, ack.gyro_range_dps)

    def accel_m_s2(self, imu_raw: np.ndarray) -> np.ndarray:
        """(..., num_imus, 3) specific force in each IMU's frame, for one frame or a batch."""
        return imu_raw[..., :3] * self.accel_lsb_m_s2

    def gyro_rad_s(self, imu_raw: np.ndarray) -> np.ndarray:
        """(..., num_imus, 3) angular rate in each IMU's frame, for one frame or a batch."""
        return imu_raw[..., 3:] * self.gyro_lsb_rad_s

    def raw_from_si(self, accel_m_s2: np.ndarray, gyro_rad_s: np.ndarray) -> np.ndarray:
        """Quantise and saturate SI samples to int16 counts, as the IMU hardware does."""
        counts = np.concatenate([accel_m_s2 / self.accel_lsb_m_s2, gyro_rad_s / self.gyro_lsb_rad_s], axis=-1)
        return np.clip(np.rint(counts), -32768, 32767).astype(np.int16)
