"""The valve controller's firmware as seen on the wire, emulated (protocol v1).

Behaviour a host can rely on, identical to the real controller's:

* Nothing streams until the host sends HELLO. HELLO answers HELLO_ACK, starts a session, sets every
  setpoint to 0 Pa (vented) and clears a latched watchdog fault.
* Per channel, bang-bang regulation with a deadband on the measured pressure: fill valve open below
  ``setpoint - band``, exhaust open above ``setpoint + band``. Setpoints are clamped to the limits;
  a fill valve never opens at or above the maximum pressure, an exhaust valve never at or below
  the minimum. OVERPRESSURE is flagged when a chamber reads more than OVERPRESSURE_MARGIN_PA above
  the maximum (the supply line pushing through a valve stuck open), never for regulation ripple.
* Watchdog: no valid host message for ``watchdog_timeout_s`` in a session vents all channels and
  latches WATCHDOG_VENTED; SETPOINTS are then refused with NACK(LATCHED) until CLEAR_FAULTS or HELLO.
* Bad frames are counted (STATUS) and dropped; malformed messages are NACKed.
* Idle telemetry (IDLE_TELEMETRY): after the host's hold time at rest (every channel regulating, no
  valve open, the joints and the wrist still), telemetry streams at the host's idle rate with the
  IDLE status bit; a setpoint change, a valve opening or motion streams the full rate again from
  that period on. Regulation and the watchdog run every period regardless.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from osor_kinematics import load_hand_kinematics
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_IMUS, NUM_JOINTS
from osor_protocol.errors import MessageError
from osor_protocol.frames import FrameDecoder, encode_frame
from osor_protocol.messages import (
    OVERPRESSURE_MARGIN_PA,
    PROTOCOL_VERSION,
    QUATERNION_LSB,
    ClearFaults,
    Codec,
    Heartbeat,
    Hello,
    HelloAck,
    IdleTelemetry,
    Message,
    MsgType,
    Nack,
    NackReason,
    Setpoints,
    Status,
    StatusFlag,
    TelemetryScale,
    ValveMode,
    ValveOverride,
    Vent,
)

from .plant import MAX_SUBSTEP_S, HandPlant, build_plant
from .settings import SimSettings

ALL_CHANNELS_MASK = (1 << NUM_CHAMBERS) - 1
# Enum members looked up once: attribute access on an Enum class is slow, and regulation runs every tick.
_REGULATE, _FILL, _EXHAUST = int(ValveMode.REGULATE), int(ValveMode.FILL), int(ValveMode.EXHAUST)


class _Periods:
    """What each control period of one ``ticks`` call left for its telemetry frame."""

    def __init__(self, count: int) -> None:
        self.streaming = np.zeros(count, dtype=bool)  # a session was active: the period streams
        self.status_due = np.zeros(count, dtype=bool)
        self.watchdog_vented = np.zeros(count, dtype=bool)
        self.idle = np.zeros(count, dtype=bool)  # streamed at the idle rate
        self.setpoint_pa = np.empty((count, NUM_CHAMBERS))
        self.settled = np.zeros(count, dtype=bool)
        self.pressure_pa = np.empty((count, NUM_CHAMBERS))  # as measured
        self.fill_open = np.empty((count, NUM_CHAMBERS), dtype=bool)
        self.exhaust_open = np.empty((count, NUM_CHAMBERS), dtype=bool)
        self.angle_rad = np.empty((count, NUM_JOINTS))
        self.velocity_rad_s = np.empty((count, NUM_JOINTS))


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
        self.modes = np.full(NUM_CHAMBERS, _REGULATE)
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
        self._ticks_per_status = max(1, settings.telemetry_rate_hz // settings.status_rate_hz)
        self._now_s = 0.0
        self._measured_pa = np.zeros(NUM_CHAMBERS)
        self.faults = settings.faults
        self.resets = 0
        self._fault_rng = np.random.default_rng([settings.seed, 2])  # faults never perturb the plant's draws
        self._jitter_rng = np.random.default_rng([settings.seed, 3])
        self._last_stamp_us = -1
        self._frozen_raw: np.ndarray | None = None  # what a frozen IMU keeps sending
        self._unsampled_s = 0.0  # how long the hand has moved since the IMUs were last sampled
        self.period_angles_rad = np.empty((0, NUM_JOINTS))  # the true angles after each period of the last ticks()
        self._idle_period_s: float | None = None  # the host's idle telemetry period; None: full rate only
        self._idle_after_s = 0.0
        self._rest_since_s: float | None = None  # since when the hand has been at rest
        self._idle_frame_due_s = 0.0  # while idle, the next period to stream
        self._status_pending = False  # a STATUS fell due in a period that did not stream

    @property
    def idle(self) -> bool:
        """Telemetry streams at the host's idle rate now: the hand has been at rest long enough."""
        return (
            self._idle_period_s is not None
            and self._rest_since_s is not None
            and self._now_s - self._rest_since_s >= self._idle_after_s
        )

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
            self._idle_period_s = None
            self._vent(ALL_CHANNELS_MASK)
            return self._frame(self.hello_ack)
        if not self.session_active:
            return self._nack(seq, msg_type, NackReason.NO_SESSION)
        if isinstance(message, Setpoints):
            if self.watchdog_vented:
                return self._nack(seq, msg_type, NackReason.LATCHED)
            setpoint_pa = np.clip(message.pressure_pa, self.settings.min_pressure_pa, self.settings.max_pressure_pa)
            if not np.array_equal(setpoint_pa, self.setpoint_pa) or (self.modes != _REGULATE).any():
                self._rest_since_s = None
            self.setpoint_pa = setpoint_pa
            self.modes[:] = _REGULATE
        elif isinstance(message, Vent):
            self._vent(message.channel_mask)
        elif isinstance(message, ValveOverride):
            if self.watchdog_vented:
                return self._nack(seq, msg_type, NackReason.LATCHED)
            self.modes = np.array([int(m) for m in message.modes])
            self._rest_since_s = None
        elif isinstance(message, ClearFaults):
            if self.watchdog_vented:
                self._rest_since_s = None
            self.watchdog_vented = False
        elif isinstance(message, IdleTelemetry):
            if message.rate_hz > self.settings.telemetry_rate_hz:
                return self._nack(seq, msg_type, NackReason.OUT_OF_RANGE)
            self._idle_period_s = 1.0 / message.rate_hz if message.rate_hz else None
            self._idle_after_s = message.after_ms * 1e-3
        elif not isinstance(message, Heartbeat):
            return self._nack(seq, msg_type, NackReason.UNKNOWN_TYPE)  # a controller->host type
        return b""

    def _vent(self, channel_mask: int) -> None:
        selected = ((channel_mask >> np.arange(NUM_CHAMBERS)) & 1).astype(bool)
        if (self.setpoint_pa[selected] != 0.0).any() or (self.modes[selected] != _REGULATE).any():
            self._rest_since_s = None
        self.setpoint_pa[selected] = 0.0
        self.modes[selected] = _REGULATE

    # -- controller loop --

    def tick(self, now_s: float, dt_s: float) -> bytes:
        """One control period ending at ``now_s``; returns the frames to stream."""
        return self.ticks(np.array([now_s]), np.array([dt_s]))[0]

    def ticks(self, time_s: np.ndarray, dt_s: np.ndarray) -> list[bytes]:
        """Control periods ending at ``time_s`` (T,), ``dt_s`` (T,) long; returns each one's frames.

        Watchdog, regulation and physics run period by period, as the valves act on each period's
        measurement; the IMU samples and telemetry payloads of all T are computed at once
        (``HandPlant.imu_samples``): a wake-up of the pty server costs much less than T single ticks."""
        count = time_s.size
        periods = _Periods(count)
        k = 0
        while k < count:
            quiet = self._quiet_periods(time_s[k:], dt_s[k:], periods, k) if self.idle else 0
            if k + quiet < count:  # the next period may change something: period by period
                self._control_period(float(time_s[k + quiet]), float(dt_s[k + quiet]), periods, k + quiet)
                quiet += 1
            k += quiet
        self.period_angles_rad = periods.angle_rad
        return self._frames(time_s, dt_s, periods)

    @property
    def next_event_s(self) -> float:
        """While idle, the device time of the next thing only the clock can bring: the next idle
        frame, the watchdog's trip or an injected reset (inf while not idle: every period streams)."""
        if not self.idle:
            return math.inf
        return min(self._idle_frame_due_s, self._watchdog_trip_s(), self._reset_s())

    def _watchdog_trip_s(self) -> float:
        """Periods ending after this time trip the watchdog (unless a host message comes first)."""
        return math.inf if self.watchdog_vented else self._last_host_message_s + self.settings.watchdog_timeout_s

    def _reset_s(self) -> float:
        reset_s = self.faults.controller_reset_at_s
        return math.inf if reset_s is None or self.resets else reset_s

    def _quiet_periods(self, time_s: np.ndarray, dt_s: np.ndarray, periods: _Periods, k: int) -> int:
        """The periods from ``k`` of an idle hand in which nothing changes, run at once; returns how
        many. They end before the watchdog trips, a reset is due or a valve would open, so state
        and draws are exactly those of running them one by one."""
        plant = self.plant
        if not plant.settled or self.faults.stuck_valve_channel is not None or plant.leaking:
            return 0
        count = min(
            int(np.searchsorted(time_s, self._watchdog_trip_s(), side="right")),
            int(np.searchsorted(time_s, self._reset_s())),
            int(np.searchsorted(time_s, self._idle_frame_due_s - 1e-9)),  # the next idle frame streams
        )
        if count == 0:
            return 0
        state = plant.rng.bit_generator.state
        measured = plant.measured_pressure_pa(count)
        fill, exhaust = self._within_limits(measured, *self._demands(measured))
        opening = np.flatnonzero((fill | exhaust).any(axis=1))
        if opening.size:  # a valve opens: the periods before it are quiet, that one is not
            count = int(opening[0])
            plant.rng.bit_generator.state = state
            measured = plant.measured_pressure_pa(count)
            if count == 0:
                return 0
        ticks = self._ticks + 1 + np.arange(count)
        status_due = self._status_pending or bool((ticks % self._ticks_per_status == 0).any())
        rows = slice(k, k + count)
        periods.watchdog_vented[rows] = self.watchdog_vented
        periods.setpoint_pa[rows] = self.setpoint_pa
        periods.pressure_pa[rows] = measured
        periods.fill_open[rows] = periods.exhaust_open[rows] = False
        periods.angle_rad[rows] = plant.angle_rad
        periods.velocity_rad_s[rows] = 0.0
        periods.settled[rows] = True
        self._status_pending = status_due and self.session_active
        self._measured_pa = measured[-1]
        self._ticks += count
        self._now_s = float(time_s[count - 1])
        plant.time_s += float(dt_s[:count].sum())
        return count

    def run_unsent(self, start_s: float, end_s: float) -> None:
        """The control periods from ``start_s`` to ``end_s``, for an emulator that fell behind real
        time: their frames are never sent, but the watchdog, the regulation and the physics still
        run, so the hand does what a controller that kept time would have made it do. They run in
        steps of the plant's longest sub-step rather than one per period: the same cost as one long
        step of the plant, with the valves regulated every 2 ms instead of held open for all of it."""
        count = max(1, math.ceil((end_s - start_s) / MAX_SUBSTEP_S))
        dt_s = (end_s - start_s) / count
        periods = _Periods(count)
        for k in range(count):
            self._control_period(start_s + (k + 1) * dt_s, dt_s, periods, k)
        self._unsampled_s += end_s - start_s

    def _control_period(self, now_s: float, dt_s: float, periods: _Periods, k: int) -> None:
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
        streaming = self._streams(now_s)
        status_due = self._status_pending or self._ticks % self._ticks_per_status == 0
        periods.streaming[k] = streaming
        periods.idle[k] = streaming and self.idle
        periods.watchdog_vented[k] = self.watchdog_vented
        periods.setpoint_pa[k] = self.setpoint_pa
        periods.status_due[k] = streaming and status_due
        self._status_pending = status_due and not streaming and self.session_active
        periods.pressure_pa[k] = self._measured_pa
        periods.fill_open[k] = self.fill_open
        periods.exhaust_open[k] = self.exhaust_open
        periods.angle_rad[k] = self.plant.angle_rad
        periods.velocity_rad_s[k] = self.plant.velocity_rad_s
        periods.settled[k] = self.plant.settled

    def _streams(self, now_s: float) -> bool:
        """Whether the period ending now streams a frame, and the hand's rest updated by it."""
        if not self.session_active:
            return False
        at_rest = self.plant.settled and not self.plant.wrist.settings.enabled and (self.modes == _REGULATE).all()
        if not at_rest:
            self._rest_since_s = None
        elif self._rest_since_s is None:
            self._rest_since_s = now_s
        if not self.idle:
            self._idle_frame_due_s = now_s + (self._idle_period_s or 0.0)
            return True
        if now_s < self._idle_frame_due_s - 1e-9:
            return False
        self._idle_frame_due_s += self._idle_period_s
        return True

    def _frames(self, time_s: np.ndarray, dt_s: np.ndarray, periods: _Periods) -> list[bytes]:
        frames = [b""] * time_s.size
        sent = np.flatnonzero(periods.streaming)
        if not sent.size:  # no session, or idle between frames: nothing to sample, nothing to send
            self._unsampled_s += float(dt_s.sum())
            return frames
        # Each sample covers the interval since its predecessor: periods that did not stream (idle,
        # outside a session) or ran unsent (run_unsent) moved the hand without sampling it, and an
        # acceleration differentiated over one period across them would be absurd.
        sampled_dt_s = np.add.reduceat(dt_s[: sent[-1] + 1], np.concatenate(([0], sent[:-1] + 1)))
        sampled_dt_s[0] += self._unsampled_s
        self._unsampled_s = float(dt_s[sent[-1] + 1 :].sum())
        time_s = time_s[sent]
        accel, gyro, valid = self.plant.imu_samples(
            time_s, sampled_dt_s, periods.angle_rad[sent], periods.velocity_rad_s[sent], bool(periods.settled.all())
        )
        raw = self.scale.raw_from_si(accel, gyro)
        fused = self.plant.imus.fused
        if fused.any():  # on-board fusion, a recursive filter: period by period
            for k, world in enumerate(self.plant.world_from_segment):
                quaternion = self.plant.imus.fused_orientations(world, float(time_s[k]))
                raw[k, fused, :4] = np.rint(quaternion / QUATERNION_LSB).astype(np.int16)
            raw[:, fused, 4:] = 0
        faults = self.faults
        faulty = time_s >= faults.imu_fault_at_s
        if faulty.any():
            if faults.imu_stop is not None:
                valid[faulty, faults.imu_stop] = False
            if faults.imu_garbage is not None:
                raw[faulty, faults.imu_garbage] = self._fault_rng.integers(-32768, 32768, (int(faulty.sum()), 6))
            if faults.imu_frozen is not None:
                if self._frozen_raw is None:
                    self._frozen_raw = raw[np.flatnonzero(faulty)[0], faults.imu_frozen].copy()
                raw[faulty, faults.imu_frozen] = self._frozen_raw
        stamps_us = np.array([self._timestamp_us(float(t)) for t in time_s])
        status = self._status_flags(periods)[sent]
        payloads = self.codec.encode_telemetry_batch(
            device_time_us=stamps_us,
            status=status,
            imu_valid=valid,
            pressure_pa=periods.pressure_pa[sent],
            fill_open=periods.fill_open[sent],
            exhaust_open=periods.exhaust_open[sent],
            imu_raw=raw,
        )
        for row, k in enumerate(sent.tolist()):
            out = self._payload_frame(MsgType.TELEMETRY, payloads[row].tobytes())
            self.telemetry_frames += 1
            if periods.status_due[k]:
                out += self._frame(self._status(int(status[row]), float(time_s[row])))
            frames[k] = out
        return frames

    def _reboot(self) -> None:
        """A brown-out reset: the session, setpoints and counters are gone; the valves close."""
        self.resets += 1
        self.session_active = False
        self.watchdog_vented = False
        self._idle_period_s = None
        self.setpoint_pa = np.zeros(NUM_CHAMBERS)
        self.modes[:] = _REGULATE
        self.decoder = FrameDecoder()
        self._tx_seq = 0

    def _regulate(self) -> None:
        measured = self._measured_pa = self.plant.measured_pressure_pa()
        fill, exhaust = self._demands(measured)
        regulate = self.modes == _REGULATE
        if not regulate.all():  # channels under VALVE_OVERRIDE
            fill = np.where(regulate, fill, self.modes == _FILL)
            exhaust = np.where(regulate, exhaust, self.modes == _EXHAUST)
        self.fill_open, self.exhaust_open = self._within_limits(measured, fill, exhaust)
        stuck = self.faults.stuck_valve_channel
        if stuck is not None:
            valves = self.fill_open if self.faults.stuck_valve == "fill" else self.exhaust_open
            valves[stuck] = self.faults.stuck_open

    def _demands(self, measured_pa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bang-bang with a deadband on measured pressures (..., 12): (fill, exhaust) wanted."""
        band = self.settings.regulation_deadband_pa
        return measured_pa < self.setpoint_pa - band, measured_pa > self.setpoint_pa + band

    def _within_limits(
        self, measured_pa: np.ndarray, fill: np.ndarray, exhaust: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """No fill valve opens at or above the maximum, no exhaust valve at or below the minimum."""
        s = self.settings
        return fill & (measured_pa < s.max_pressure_pa), exhaust & (measured_pa > s.min_pressure_pa)

    def _status_flags(self, periods: _Periods) -> np.ndarray:
        """Each period's status word (T,), from what the period left."""
        band, highest = self.settings.regulation_deadband_pa, self.settings.max_pressure_pa + OVERPRESSURE_MARGIN_PA
        measured = periods.pressure_pa
        venting = ((periods.setpoint_pa == 0.0) & (np.abs(measured) > band)).any(axis=1)
        return (
            periods.streaming * StatusFlag.SESSION_ACTIVE.value
            | periods.watchdog_vented * StatusFlag.WATCHDOG_VENTED.value
            | venting * StatusFlag.VENTING.value
            | (measured.max(axis=1) > highest) * StatusFlag.OVERPRESSURE.value
            | periods.idle * StatusFlag.IDLE.value
        )

    def _timestamp_us(self, now_s: float) -> int:
        """The frame's timestamp: the period's end, jittered as a real IMU's sampling instant is
        (never going backwards, so the host's unwrapping stays sound)."""
        jitter_s = self.settings.imu.timestamp_jitter_s
        stamp_us = round((now_s + (self._jitter_rng.normal(0.0, jitter_s) if jitter_s else 0.0)) * 1e6)
        self._last_stamp_us = stamp_us = max(stamp_us, self._last_stamp_us + 1)
        return stamp_us

    def _status(self, fault_flags: int, now_s: float) -> Status:
        stats = self.decoder.stats
        return Status(
            fault_flags=fault_flags,
            watchdog_trips=self.watchdog_trips,
            rx_frames_ok=stats.frames_ok,
            rx_crc_errors=stats.crc_errors,
            rx_framing_errors=stats.framing_errors + stats.oversize_dropped,
            tx_frames_dropped=self.tx_frames_dropped,
            uptime_ms=int(now_s * 1e3) % (1 << 32),
        )

    def _nack(self, seq: int, msg_type: int, reason: NackReason) -> bytes:
        return self._frame(Nack(seq, msg_type, reason))

    def _frame(self, message: Message) -> bytes:
        return self._payload_frame(*self.codec.encode(message))

    def _payload_frame(self, msg_type: int, payload: bytes) -> bytes:
        self._tx_seq = (self._tx_seq + 1) % (1 << 16)
        return encode_frame(msg_type, self._tx_seq, payload)


def build_firmware(settings: SimSettings, config_directory: Path | None = None) -> ControllerFirmware:
    """A controller with its plant, geometry and actuators from the config folder, seeded by settings."""
    return ControllerFirmware(settings, build_plant(settings, load_hand_kinematics(config_directory), config_directory))
