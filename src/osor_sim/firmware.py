"""The valve controller's firmware as seen on the wire, emulated (protocol v1).

Behaviour a host can rely on, identical to the real controller's:

* Nothing streams until the host sends HELLO. HELLO answers HELLO_ACK, starts a session, sets every
  setpoint to 0 Pa (vented) and clears a latched watchdog fault.
* Per channel, bang-bang regulation with a deadband on the measured pressure: fill valve open below
  ``setpoint - band``, exhaust open above ``setpoint + band``. Setpoints are clamped to the limits;
  a fill valve never opens above the maximum pressure (OVERPRESSURE), an exhaust valve never below
  the minimum.
* Watchdog: no valid host message for ``watchdog_timeout_s`` in a session vents all channels and
  latches WATCHDOG_VENTED; SETPOINTS are then refused with NACK(LATCHED) until CLEAR_FAULTS or HELLO.
* Bad frames are counted (STATUS) and dropped; malformed messages are NACKed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from osor_kinematics import load_hand_kinematics
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_IMUS
from osor_protocol.errors import MessageError
from osor_protocol.frames import FrameDecoder, encode_frame
from osor_protocol.messages import (
    PROTOCOL_VERSION,
    QUATERNION_LSB,
    ClearFaults,
    Codec,
    Heartbeat,
    Hello,
    HelloAck,
    Message,
    MsgType,
    Nack,
    NackReason,
    Setpoints,
    Status,
    StatusFlag,
    Telemetry,
    TelemetryScale,
    ValveMode,
    ValveOverride,
    Vent,
)

from .plant import HandPlant, build_plant
from .settings import SimSettings

ALL_CHANNELS_MASK = (1 << NUM_CHAMBERS) - 1


def _is_known_type(msg_type: int) -> bool:
    try:
        MsgType(msg_type)
    except ValueError:
        return False
    return True


class ControllerFirmware:
    """Protocol handling, regulation and watchdog around a HandPlant. Time is always an argument."""

    def __init__(self, settings: SimSettings, plant: HandPlant) -> None:
        self.settings = settings
        self.plant = plant
        self.codec = Codec(NUM_CHAMBERS, NUM_IMUS)
        self.decoder = FrameDecoder()
        self.hello_ack = HelloAck(
            protocol_version=PROTOCOL_VERSION,
            firmware_version=settings.firmware_version,
            num_channels=NUM_CHAMBERS,
            num_imus=NUM_IMUS,
            quaternion_imu_mask=int(np.sum(1 << np.flatnonzero(plant.imus.fused))),
            telemetry_rate_hz=settings.telemetry_rate_hz,
            accel_range_g=settings.imu.accel_range_g,
            gyro_range_dps=settings.imu.gyro_range_dps,
            min_pressure_pa=int(settings.min_pressure_pa),
            max_pressure_pa=int(settings.max_pressure_pa),
            watchdog_timeout_ms=round(settings.watchdog_timeout_s * 1e3),
        )
        self.scale = TelemetryScale.from_hello(self.hello_ack)
        self.setpoint_pa = np.zeros(NUM_CHAMBERS)
        self.modes = np.full(NUM_CHAMBERS, int(ValveMode.REGULATE))
        self.fill_open = np.zeros(NUM_CHAMBERS, dtype=bool)
        self.exhaust_open = np.zeros(NUM_CHAMBERS, dtype=bool)
        self.session_active = False
        self.watchdog_vented = False
        self.watchdog_trips = 0
        self.tx_frames_dropped = 0
        self.telemetry_frames = 0  # TELEMETRY frames produced (before any injected byte fault)
        self._last_host_message_s = 0.0
        self._tx_seq = 0
        self._ticks = 0
        self._now_s = 0.0
        self._measured_pa = np.zeros(NUM_CHAMBERS)
        self.faults = settings.faults
        self.resets = 0
        self._fault_rng = np.random.default_rng([settings.seed, 2])  # faults never perturb the plant's draws
        self._jitter_rng = np.random.default_rng([settings.seed, 3])
        self._last_stamp_us = -1

    # -- host -> controller --

    @property
    def time_s(self) -> float:
        """The device clock at the last tick (the newest frame's time, before timestamp jitter)."""
        return self._now_s

    def receive(self, data: bytes, now_s: float) -> bytes:
        """Handle received bytes; returns the reply frames to send (HELLO_ACK, NACK)."""
        replies = bytearray()
        for frame in self.decoder.feed(data):
            try:
                message = self.codec.decode(frame.msg_type, frame.payload)
            except MessageError:
                reason = NackReason.BAD_LENGTH if _is_known_type(frame.msg_type) else NackReason.UNKNOWN_TYPE
                replies += self._nack(frame.seq, frame.msg_type, reason)
                continue
            self._last_host_message_s = now_s
            replies += self._handle(message, frame.seq, frame.msg_type)
        return bytes(replies)

    def _handle(self, message: Message, seq: int, msg_type: int) -> bytes:
        if isinstance(message, Hello):
            if message.protocol_version != PROTOCOL_VERSION:
                return self._nack(seq, msg_type, NackReason.OUT_OF_RANGE)
            self.session_active = True
            self.watchdog_vented = False
            self._vent(ALL_CHANNELS_MASK)
            return self._frame(self.hello_ack)
        if not self.session_active:
            return self._nack(seq, msg_type, NackReason.NO_SESSION)
        if isinstance(message, Setpoints):
            if self.watchdog_vented:
                return self._nack(seq, msg_type, NackReason.LATCHED)
            self.setpoint_pa = np.clip(
                message.pressure_pa, self.settings.min_pressure_pa, self.settings.max_pressure_pa
            )
            self.modes[:] = int(ValveMode.REGULATE)
        elif isinstance(message, Vent):
            self._vent(message.channel_mask)
        elif isinstance(message, ValveOverride):
            if self.watchdog_vented:
                return self._nack(seq, msg_type, NackReason.LATCHED)
            self.modes = np.array([int(m) for m in message.modes])
        elif isinstance(message, ClearFaults):
            self.watchdog_vented = False
        elif not isinstance(message, Heartbeat):
            return self._nack(seq, msg_type, NackReason.UNKNOWN_TYPE)  # a controller->host type
        return b""

    def _vent(self, channel_mask: int) -> None:
        selected = ((channel_mask >> np.arange(NUM_CHAMBERS)) & 1).astype(bool)
        self.setpoint_pa[selected] = 0.0
        self.modes[selected] = int(ValveMode.REGULATE)

    # -- controller loop --

    def tick(self, now_s: float, dt_s: float) -> bytes:
        """One control period: watchdog, regulation, physics; returns the frames to stream."""
        self._now_s = now_s
        reset_at = self.faults.controller_reset_at_s
        if reset_at is not None and self.resets == 0 and now_s >= reset_at:
            self._reboot()
        if (
            self.session_active
            and not self.watchdog_vented
            and now_s - self._last_host_message_s > self.settings.watchdog_timeout_s
        ):
            self.watchdog_vented = True
            self.watchdog_trips += 1
            self._vent(ALL_CHANNELS_MASK)
        self._regulate()
        self.plant.step(dt_s, self.fill_open, self.exhaust_open)
        self._ticks += 1
        if not self.session_active:
            return b""
        out = self._frame(self._telemetry())
        self.telemetry_frames += 1
        if self._ticks % max(1, self.settings.telemetry_rate_hz // self.settings.status_rate_hz) == 0:
            out += self._frame(self._status())
        return out

    def _reboot(self) -> None:
        """A brown-out reset: the session, setpoints and counters are gone; the valves close."""
        self.resets += 1
        self.session_active = False
        self.watchdog_vented = False
        self.setpoint_pa = np.zeros(NUM_CHAMBERS)
        self.modes[:] = int(ValveMode.REGULATE)
        self.decoder = FrameDecoder()
        self._tx_seq = 0

    def _regulate(self) -> None:
        s = self.settings
        measured = self._measured_pa = self.plant.measured_pressure_pa()
        regulate = self.modes == ValveMode.REGULATE
        band = s.regulation_deadband_pa
        fill = np.where(regulate, measured < self.setpoint_pa - band, self.modes == ValveMode.FILL)
        exhaust = np.where(regulate, measured > self.setpoint_pa + band, self.modes == ValveMode.EXHAUST)
        self.fill_open = fill & (measured < s.max_pressure_pa)
        self.exhaust_open = exhaust & (measured > s.min_pressure_pa)
        stuck = self.faults.stuck_valve_channel
        if stuck is not None:
            valves = self.fill_open if self.faults.stuck_valve == "fill" else self.exhaust_open
            valves[stuck] = self.faults.stuck_open

    def status_flags(self) -> StatusFlag:
        # Plain int arithmetic, one StatusFlag at the end: IntFlag operators cost microseconds each.
        measured = self._measured_pa
        venting = bool(((self.setpoint_pa == 0.0) & (np.abs(measured) > self.settings.regulation_deadband_pa)).any())
        return StatusFlag(
            int(self.session_active) * StatusFlag.SESSION_ACTIVE.value
            | int(self.watchdog_vented) * StatusFlag.WATCHDOG_VENTED.value
            | int(venting) * StatusFlag.VENTING.value
            | int(bool(measured.max() > self.settings.max_pressure_pa)) * StatusFlag.OVERPRESSURE.value
        )

    def _telemetry(self) -> Telemetry:
        accel, gyro, valid = self.plant.imu_samples()
        raw = self.scale.raw_from_si(accel, gyro)
        fused = self.plant.imus.fused
        if fused.any():
            quaternion = self.plant.imus.fused_orientations(self.plant.world_from_segment, self.plant.time_s)
            raw[fused, :4] = np.rint(quaternion / QUATERNION_LSB).astype(np.int16)
            raw[fused, 4:] = 0
        faults = self.faults
        if self._now_s >= faults.imu_fault_at_s:
            if faults.imu_stop is not None:
                valid[faults.imu_stop] = False
            if faults.imu_garbage is not None:
                raw[faults.imu_garbage] = self._fault_rng.integers(-32768, 32768, 6)
        return Telemetry(
            device_time_us=self._timestamp_us(),
            status=self.status_flags(),
            imu_valid=valid,
            pressure_pa=self._measured_pa,
            fill_open=self.fill_open,
            exhaust_open=self.exhaust_open,
            imu_raw=raw,
        )

    def _timestamp_us(self) -> int:
        """The frame's timestamp: the tick's time, jittered as a real IMU's sampling instant is
        (never going backwards, so the host's unwrapping stays sound)."""
        jitter_s = self.settings.imu.timestamp_jitter_s
        stamp_us = round((self._now_s + (self._jitter_rng.normal(0.0, jitter_s) if jitter_s else 0.0)) * 1e6)
        self._last_stamp_us = stamp_us = max(stamp_us, self._last_stamp_us + 1)
        return stamp_us

    def _status(self) -> Status:
        stats = self.decoder.stats
        return Status(
            fault_flags=int(self.status_flags()),
            watchdog_trips=self.watchdog_trips,
            rx_frames_ok=stats.frames_ok,
            rx_crc_errors=stats.crc_errors,
            rx_framing_errors=stats.framing_errors + stats.oversize_dropped,
            tx_frames_dropped=self.tx_frames_dropped,
            uptime_ms=int(self._now_s * 1e3) % (1 << 32),
        )

    def _nack(self, seq: int, msg_type: int, reason: NackReason) -> bytes:
        return self._frame(Nack(seq, msg_type, reason))

    def _frame(self, message: Message) -> bytes:
        msg_type, payload = self.codec.encode(message)
        self._tx_seq = (self._tx_seq + 1) % (1 << 16)
        return encode_frame(msg_type, self._tx_seq, payload)


def build_firmware(settings: SimSettings, config_directory: Path | None = None) -> ControllerFirmware:
    """A controller with its plant, geometry and actuators from the config folder, seeded by settings."""
    return ControllerFirmware(settings, build_plant(settings, load_hand_kinematics(config_directory), config_directory))
