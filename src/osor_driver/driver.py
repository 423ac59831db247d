"""The driver loop: one thread reads telemetry, estimates joint angles, hands samples on, and keeps
the link and the hand safe.

Measured on this machine (issue 5): a reader thread that decodes and publishes itself keeps the
telemetry -> publish latency lowest, so the thread calls ``sink`` directly; the ROS node's sink
only builds messages. The thread does only the work an output needs: it decodes and fuses frames
in batches that end at each sample the sink is given (``set_output_every``; at most MAX_BATCH_S),
and sleeps through the frames in between, waking just before the next output is due (every
wake-up costs tens of microseconds of cold caches). The sink gets the estimator's prediction; the
batch's angle measurement and the hardware guard run after it, off the latency path. The same
thread streams setpoints and heartbeats, so a stalled driver lets the controller's watchdog vent
the hand, which is the safe outcome; only a new command's first step is written by the commanding
thread, at once (waiting for the read thread cost ~1 ms at the median).

Safety, in depth:

* the controller vents on every handshake (start and reconnect); the driver then holds 0 Pa until
  a new command arrives;
* commands are validated, clamped to per-chamber limits and slew-limited before they are sent;
* an e-stop vents everything and latches: commands are refused until ``enable(True)``;
* a hardware fault vents everything and latches the e-stop: an overpressure (a chamber above its
  limit, or the controller's flag) or a chamber that does not follow a steady setpoint (stuck valve);
* on link loss the driver attempts a vent, marks its outputs stale, reconnects with backoff and
  re-handshakes; a controller that lost its session (NACK "no session") is re-handshaken at once;
* :meth:`HandDriver.vent_and_close` vents and waits for the chambers to empty on every exit.

Nothing raises out of the read loop: link errors become a state and a message to ``on_error``.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import serial

from osor_estimator import EstimatorSettings, HingeFilter, JointFrames
from osor_estimator.palm_attitude import PalmAttitude
from osor_estimator.quaternion_imus import QuaternionImus
from osor_kinematics import HandKinematics
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_IMUS
from osor_protocol.messages import (
    QUATERNION_LSB,
    STANDARD_GRAVITY_M_S2,
    ClearFaults,
    Heartbeat,
    HelloAck,
    Message,
    Nack,
    NackReason,
    Setpoints,
    Status,
    StatusFlag,
    TelemetryBatch,
    TelemetryPayload,
    TelemetryScale,
    Vent,
)

from .commands import CommandError, PressureLimits, SlewLimiter, ValidatedCommand, validate_command
from .link import ControllerLink, LinkError

ALL_CHANNELS = (1 << NUM_CHAMBERS) - 1
DEVICE_CLOCK_WRAP_US = 1 << 32
VENTED_BELOW_PA = 2_000.0  # twice the controller's regulation deadband
VENT_SETTLE_S = 0.1  # the chambers must stay vented this long before the port closes
OVERPRESSURE_MARGIN_PA = 5_000.0  # above a chamber's limit by this much is a fault, not regulation ripple
TRACKING_PROGRESS_PA = 1_000.0  # a chamber this much closer to its setpoint than before is still following it
MAX_PLAUSIBLE_ACCEL_M_S2 = 4 * STANDARD_GRAVITY_M_S2  # a hand on a robot arm; beyond is a broken sample
MAX_PLAUSIBLE_RATE_RAD_S = 20.0  # ~1150 deg/s: beyond what the pneumatic joints (or a wrist) reach
VALVE_ACTIVITY_TIME_CONSTANT_S = 1.0  # averaging of each channel's valve-open fraction
# The freshest-delay baseline may rise this fast (s per s): a backlog after a stall drains far faster,
# so its frames still count as late, while a device clock drifting by 100 ppm is absorbed 100 times
# over. It also times the read thread's rest: rising 50 us per 5-ms output cycle, it predicts the next
# output at most that much late (0.05 woke the thread after the output in ~1 % of cycles).
BASELINE_RECOVERY = 0.01
# Frames are decoded and fused in batches, at most this long, ending at each sample the sink is
# given: numpy's per-call cost dominates at one frame, so a batch costs about what one frame does.
MAX_BATCH_S = 0.005
# After an output the read thread sleeps through the frames before the next one and wakes this many
# frame periods ahead of it: two wake-ups per output instead of one per frame (each costs tens of
# microseconds of cold caches), while the output frame is still read the moment it arrives.
REST_MARGIN_FRAMES = 0.6


class LinkState(StrEnum):
    CONNECTING = "connecting"
    CONNECTED = "connected"
    LOST = "lost"
    CLOSED = "closed"


@dataclass(frozen=True)
class HandSample:
    """Everything one telemetry frame tells, in SI units and contract order."""

    index: int  # the frame's number among all received (HandDriver.samples_received), for decimation
    receive_time_ns: int  # host clock (the sink's clock) when the frame was decoded
    read_time_s: float  # monotonic time the bytes were read, for latency measurement
    device_time_s: float  # controller clock, unwrapped
    device_time_us: int  # controller clock as sent (wraps at 2**32), to match controller-side logs
    pressure_pa: np.ndarray
    angle_rad: np.ndarray
    velocity_rad_s: np.ndarray
    accel_m_s2: np.ndarray
    gyro_rad_s: np.ndarray
    imu_valid: np.ndarray
    status: StatusFlag
    palm_quaternion: np.ndarray | None = None  # world from palm-base sensor, if orientations are fused


@dataclass(frozen=True)
class DriverSettings:
    heartbeat_period_s: float = 0.1
    handshake_timeout_s: float = 2.0
    vent_timeout_s: float = 5.0  # the palm lines take ~2 s to vent from -50 kPa
    stale_after_s: float = 0.1  # no telemetry for this long: outputs are stale
    link_timeout_s: float = 1.0  # no telemetry for this long: the link is lost, reconnect
    max_frame_lag_s: float = 0.05  # a frame this much older than the freshest seen is not published
    reconnect_backoff_s: tuple[float, float] = (0.1, 2.0)  # first and longest wait between attempts
    setpoint_period_s: float = 0.01  # setpoints stream at this period while slewing
    slew_pa_per_s: float = 1_000_000.0  # per chamber; 1 MPa/s lets a gesture ramp through unhindered
    start_enabled: bool = True  # False: refuse commands until enable(True)
    tracking_fault_pa: float = 15_000.0  # a chamber this far from its setpoint ...
    tracking_fault_s: float = 1.0  # ... for this long, with the setpoint steady and no progress, has a hardware fault
    limits: PressureLimits = field(default_factory=PressureLimits.uniform)
    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)
    fuse_orientations: bool = False  # also track the palm's attitude, for every IMU's orientation


@dataclass
class DriverCounters:
    """What went wrong, and how often; shown on /diagnostics."""

    link_losses: int = 0
    reconnects: int = 0
    reconnect_failures: int = 0
    late_frames: int = 0  # decoded but not published: older than max_frame_lag_s
    implausible_imu_samples: np.ndarray = field(default_factory=lambda: np.zeros(NUM_IMUS, dtype=np.int64))
    invalid_imu_samples: np.ndarray = field(default_factory=lambda: np.zeros(NUM_IMUS, dtype=np.int64))
    overpressure_vents: int = 0
    tracking_faults: int = 0
    estops: int = 0
    commands_rejected: int = 0


class HandDriver:
    """Owns the link, the estimator and the read thread."""

    def __init__(
        self,
        link: ControllerLink,
        kinematics: HandKinematics,
        *,
        frames: JointFrames | None = None,
        sink: Callable[[HandSample], None],
        clock_ns: Callable[[], int],
        settings: DriverSettings = DriverSettings(),
        on_error: Callable[[str], None] = lambda message: None,
    ) -> None:
        self.link = link
        self.settings = settings
        self.frames = JointFrames.from_kinematics(kinematics) if frames is None else frames
        self._scale: TelemetryScale | None = None
        self._quaternion_imus: QuaternionImus | None = None  # IMUs that fuse on board, from HELLO_ACK
        self.estimator = self._new_estimator()
        self.attitude = PalmAttitude(kinematics) if settings.fuse_orientations else None
        self.counters = DriverCounters()
        self._slew = SlewLimiter(np.full(NUM_CHAMBERS, settings.slew_pa_per_s))
        self._sink = sink
        self._clock_ns = clock_ns
        self._on_error = on_error
        self.state = LinkState.CONNECTING
        self.enabled = settings.start_enabled
        self.stale = True
        self.hello: HelloAck | None = None
        self.last_status: Status | None = None
        self.last_sample: HandSample | None = None
        self.last_command: ValidatedCommand | None = None
        self.samples_received = 0
        self.output_every = 1  # every n-th sample goes to the sink (set_output_every)
        self._max_batch = 1  # frames per batch at most, from the telemetry rate
        self._pending: list[bytes] = []  # telemetry payloads not decoded yet ...
        self._pending_read_s: list[float] = []  # ... and when each was read
        self.target_pa = np.zeros(NUM_CHAMBERS)  # what the user asked for (clamped)
        self.setpoint_pa = np.zeros(NUM_CHAMBERS)  # what was last sent (slew-limited)
        self.valve_activity = np.zeros(NUM_CHAMBERS)  # recent fraction of time each channel's valves were open
        self.fault = ""  # the last hardware fault that latched the e-stop
        self._off_setpoint_s = np.zeros(NUM_CHAMBERS)  # time far from the setpoint without getting closer
        self._closest_pa = np.full(NUM_CHAMBERS, np.inf)  # closest a chamber has come since it went off
        self._guarded_setpoint_pa = np.zeros(NUM_CHAMBERS)  # the setpoints the last check compared against
        self._stop = threading.Event()
        self._wake = threading.Event()  # ends the read thread's rest: a command, a stop
        # Setpoints go out from the read thread and from a commanding thread: target, setpoint, the
        # step's timing and the send change together, so no step can slip in after a vent.
        self._setpoints = threading.Lock()
        self._frame_period_s = 0.001  # the controller's telemetry period, from HELLO_ACK
        self._closing = False
        self._thread: threading.Thread | None = None
        self._reset_session_clocks()

    def _reset_session_clocks(self) -> None:
        self._device_clock_us: int | None = None
        self._device_time_s = 0.0
        self._clock_offset_s: float | None = None
        self._last_telemetry = time.monotonic()
        self._next_heartbeat = 0.0
        self._next_setpoint = 0.0
        self._resync = False
        self._pending, self._pending_read_s = [], []
        self._next_output_s: float | None = None  # earliest the next output frame can be read, until the rest

    # ---- connection ---------------------------------------------------------------------------------

    def connect(self) -> HelloAck:
        """Open the port and handshake; the controller vents on HELLO, so the hand starts safe."""
        self._adopt(self.link.open(self.settings.handshake_timeout_s))
        self._check_limits(self.hello)
        self._start_session()
        return self.hello

    def _adopt(self, ack: HelloAck) -> None:
        """Take the telemetry's scales, quaternion IMUs and rate from the controller's HELLO_ACK."""
        self.hello, self._scale = ack, TelemetryScale.from_hello(ack)
        mask = (ack.quaternion_imu_mask >> np.arange(NUM_IMUS)) & 1 == 1
        self._quaternion_imus = QuaternionImus(mask) if mask.any() else None
        self._max_batch = max(1, round(ack.telemetry_rate_hz * MAX_BATCH_S))
        self._frame_period_s = 1.0 / max(ack.telemetry_rate_hz, 1)

    def _start_session(self) -> None:
        self.state = LinkState.CONNECTED
        self.target_pa = np.zeros(NUM_CHAMBERS)
        self.setpoint_pa = np.zeros(NUM_CHAMBERS)
        self.last_command = validate_command(np.zeros(NUM_CHAMBERS), self.settings.limits)
        self.estimator = self._new_estimator()
        if self.attitude is not None:
            self.attitude = PalmAttitude(self.attitude.kinematics)
        self._reset_session_clocks()

    def sensor_orientations(self, sample: HandSample) -> np.ndarray | None:
        """World-from-sensor quaternions (13, 4) of every IMU at ``sample``, if orientations are fused."""
        if self.attitude is None or sample.palm_quaternion is None:
            return None
        return self.attitude.sensor_orientations(sample.angle_rad, sample.palm_quaternion)

    def _new_estimator(self) -> HingeFilter:
        """A fresh estimator; with a session, its saturation limits are the controller's full scales."""
        if self._scale is None:
            return HingeFilter(self.frames, self.settings.estimator)
        full_scale = (32767 * self._scale.accel_lsb_m_s2, 32767 * self._scale.gyro_lsb_rad_s)
        fused = None if self._quaternion_imus is None else self._quaternion_imus.mask
        return HingeFilter(self.frames, self.settings.estimator, full_scale=full_scale, gravity_only_imus=fused)

    def _check_limits(self, ack: HelloAck) -> None:
        """Refuse settings the controller cannot honour: limits beyond its own, or heartbeats too
        sparse for its watchdog (a late one would vent the hand)."""
        limits = self.settings.limits
        if np.any(limits.min_pa < ack.min_pressure_pa) or np.any(limits.max_pa > ack.max_pressure_pa):
            self.link.close()
            raise LinkError(
                f"configured limits {limits.min_pa.min():.0f}..{limits.max_pa.max():.0f} Pa exceed the "
                f"controller's {ack.min_pressure_pa}..{ack.max_pressure_pa} Pa"
            )
        watchdog_s = ack.watchdog_timeout_ms * 1e-3
        if self.settings.heartbeat_period_s > watchdog_s / 2:
            self.link.close()
            raise LinkError(
                f"heartbeat_period_s {self.settings.heartbeat_period_s} s is more than half the controller's "
                f"watchdog timeout ({watchdog_s} s): one late heartbeat would vent the hand"
            )

    def reconfigure(self, settings: DriverSettings) -> None:
        """Apply new limits and slew rate at run time (other settings only take effect on reconnect)."""
        self._slew = SlewLimiter(np.full(NUM_CHAMBERS, settings.slew_pa_per_s))
        self.settings = settings
        self.target_pa = np.clip(self.target_pa, settings.limits.min_pa, settings.limits.max_pa)

    def set_output_every(self, every: int) -> None:
        """Give the sink every ``every``-th sample only (the fastest output's decimation); between
        them frames are fused in batches, which is most of what makes 1 kHz telemetry cheap."""
        if every < 1:
            raise ValueError(f"output_every must be >= 1, got {every}")
        self.output_every = every

    def start_reading(self) -> None:
        """Start the read thread: samples reach the sink from now on."""
        self._thread = threading.Thread(target=self._run, name="osor-driver-reader", daemon=True)
        self._thread.start()

    # ---- commands (any thread) -----------------------------------------------------------------------

    def command(self, pressure_pa: np.ndarray) -> ValidatedCommand:
        """Validate and clamp 12 targets; they are streamed slew-limited. Raises CommandError if refused."""
        try:
            if self._closing:
                raise CommandError("the driver is shutting down and venting: command refused")
            if not self.enabled:
                raise CommandError("e-stop latched: call the enable service before commanding")
            if self.state is not LinkState.CONNECTED:
                raise CommandError(f"link {self.state.value}: command refused")
            command = validate_command(pressure_pa, self.settings.limits)
        except CommandError:
            self.counters.commands_rejected += 1
            raise
        watchdog_vented = self.last_sample is not None and StatusFlag.WATCHDOG_VENTED in self.last_sample.status
        if watchdog_vented:  # a fresh command after a watchdog vent means the host is back: release the latch
            self._on_error("controller watchdog had vented the hand; clearing the fault for a new command")
            try:
                self.link.send(ClearFaults())
            except (serial.SerialException, LinkError, OSError) as error:
                self.counters.commands_rejected += 1
                raise CommandError(f"the controller's fault could not be cleared ({error}): command refused") from None
        with self._setpoints:
            if watchdog_vented:  # the controller vented to 0 Pa: the slew to the new target starts there
                self.setpoint_pa = np.zeros(NUM_CHAMBERS)
            self.target_pa = command.pressure_pa
            self.last_command = command
            self._next_setpoint = 0.0
            try:  # the first step goes out from this thread, now: the read thread may be busy or resting
                if not np.array_equal(self.setpoint_pa, self.target_pa):
                    self._step_setpoint(time.monotonic())
            except (serial.SerialException, LinkError, OSError):
                pass  # the link is failing: the read thread sends the step on its next pass, or finds it lost
        self._wake.set()  # the read thread streams the rest: it must not sleep through the next step
        return command

    def _step_setpoint(self, now: float) -> None:
        """Send the next slew-limited step toward the target, if it is due (hold ``_setpoints``)."""
        if now < self._next_setpoint:
            return  # another thread just sent it
        dt = self.settings.setpoint_period_s
        self.setpoint_pa = self._slew.step(self.setpoint_pa, self.target_pa, dt)
        self.link.send(Setpoints(self.setpoint_pa))
        self._next_setpoint = now + dt
        self._next_heartbeat = now + self.settings.heartbeat_period_s

    def vent(self) -> None:
        """Command every chamber to 0 Pa gauge, at once (no slew limit); no setpoint step can follow it."""
        with self._setpoints:
            self.target_pa = np.zeros(NUM_CHAMBERS)
            self.setpoint_pa = np.zeros(NUM_CHAMBERS)
            self.last_command = validate_command(np.zeros(NUM_CHAMBERS), self.settings.limits)
            self.link.send(Vent(ALL_CHANNELS))

    def estop(self) -> None:
        """Vent everything and refuse commands until enable(True)."""
        self.enabled = False
        self.counters.estops += 1
        try:
            self.vent()
        except (serial.SerialException, LinkError, OSError) as error:
            self._on_error(f"e-stop: vent could not be sent ({error}); the controller watchdog will vent")

    def enable(self, on: bool) -> None:
        """Release (True) or engage (False) the e-stop latch."""
        if on:
            self.enabled = True
            self.fault = ""
        else:
            self.estop()

    def is_vented(self) -> bool:
        sample = self.last_sample
        return sample is not None and bool(np.all(np.abs(sample.pressure_pa) < VENTED_BELOW_PA))

    def vent_and_close(self) -> bool:
        """Vent, wait until the chambers read near 0 Pa (or the timeout), stop and close. Returns vented."""
        vented = False
        self._closing = True  # from here on no command may re-pressurise the hand
        if self.state is LinkState.CONNECTED:
            try:
                self.vent()
                vented = self._wait_until_vented()
            except (serial.SerialException, LinkError, OSError) as error:
                self._on_error(f"could not vent on close: {error}")
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.link.close()
        self.state = LinkState.CLOSED
        return vented

    def _wait_until_vented(self) -> bool:
        """True once every chamber has read near 0 Pa for VENT_SETTLE_S, False at the vent timeout."""
        deadline = time.monotonic() + self.settings.vent_timeout_s
        vented_since: float | None = None
        while (now := time.monotonic()) < deadline:
            if not self.is_vented():
                vented_since = None
            elif vented_since is None:
                vented_since = now
            elif now - vented_since >= VENT_SETTLE_S:
                return True
            time.sleep(0.005)
        return False

    # ---- the read thread ------------------------------------------------------------------------------

    def _run(self) -> None:
        _above_the_other_threads_if_realtime()
        backoff = self.settings.reconnect_backoff_s[0]
        while not self._stop.is_set():
            if self.state is not LinkState.CONNECTED:
                if self._stop.wait(backoff):
                    break
                backoff = min(2 * backoff, self.settings.reconnect_backoff_s[1])
                self._reconnect()
                if self.state is LinkState.CONNECTED:
                    backoff = self.settings.reconnect_backoff_s[0]
                continue
            try:
                self._serve()
            except (serial.SerialException, LinkError, OSError, ValueError) as error:
                if not self._stop.is_set():
                    self._lose(str(error) or type(error).__name__)

    def _serve(self) -> None:
        """One pass: read what is waiting, handle it, check freshness, stream setpoints or a heartbeat."""
        messages = self.link.read()
        read_time = time.monotonic()
        for message in messages:
            self._handle(message, read_time)
        if self._resync:
            raise LinkError("the controller has no session (it was reset); re-handshaking")
        now = time.monotonic()
        silent_s = now - self._last_telemetry
        self.stale = silent_s > self.settings.stale_after_s
        if silent_s > self.settings.link_timeout_s:
            raise LinkError(f"no telemetry for {silent_s:.2f} s")
        slewing = not np.array_equal(self.setpoint_pa, self.target_pa)
        if slewing:
            with self._setpoints:
                self._step_setpoint(now)
        elif now >= self._next_heartbeat:
            self.link.send(Heartbeat())
            self._next_heartbeat = now + self.settings.heartbeat_period_s
        self._rest(now, slewing)

    def _rest(self, now: float, slewing: bool) -> None:
        """After an output, sleep until REST_MARGIN_FRAMES before the next one can arrive (or a
        command, a setpoint step or a heartbeat is due); the frames in between are read at once on waking."""
        due_s, self._next_output_s = self._next_output_s, None
        if due_s is None or self.output_every <= REST_MARGIN_FRAMES + 1:
            return
        wake_s = min(due_s - REST_MARGIN_FRAMES * self._frame_period_s, self._next_heartbeat)
        if slewing:
            wake_s = min(wake_s, self._next_setpoint)
        if wake_s > now and self._wake.wait(wake_s - now):
            self._wake.clear()

    def _handle(self, message: Message | TelemetryPayload, read_time: float) -> None:
        if isinstance(message, TelemetryPayload):
            self._pending.append(message.payload)
            self._pending_read_s.append(read_time)
            self._last_telemetry = read_time
            self.samples_received += 1
            if self.samples_received % self.output_every == 0 or len(self._pending) >= self._max_batch:
                self._fuse_pending()
        elif isinstance(message, Status):
            self.last_status = message
        elif isinstance(message, Nack) and message.reason is NackReason.NO_SESSION:
            self._resync = True

    def _fuse_pending(self) -> None:
        batch, read_s = self.link.codec.decode_telemetry_batch(self._pending), self._pending_read_s
        self._pending, self._pending_read_s = [], []
        self._on_telemetry(batch, read_s)

    def _lose(self, reason: str) -> None:
        self.state = LinkState.LOST
        self.stale = True
        self.counters.link_losses += 1
        try:
            self.link.send(Vent(ALL_CHANNELS))
            vent = "vent sent"
        except (serial.SerialException, LinkError, OSError):
            vent = "vent could not be sent; the controller watchdog vents"
        self.link.close()
        self._on_error(f"serial link lost: {reason}; {vent}; outputs stale; reconnecting")

    def _reconnect(self) -> None:
        try:
            ack = self.link.open(self.settings.handshake_timeout_s)
        except LinkError as error:
            self.counters.reconnect_failures += 1
            if self.counters.reconnect_failures == 1 or self.counters.reconnect_failures % 10 == 0:
                self._on_error(f"reconnect failed ({self.counters.reconnect_failures}x): {error}")
            return
        self._adopt(ack)
        self.counters.reconnects += 1
        self._start_session()
        self._on_error("reconnected; the controller vented on the handshake and holds 0 Pa until the next command")

    # ---- telemetry -----------------------------------------------------------------------------------

    def _unwrap_device_times(self, device_time_us: list[int]) -> list[float]:
        """Seconds since each frame's predecessor (0 for a session's first), from the wrapping clock.

        Python integers: for the few frames of a batch they are several times cheaper than numpy."""
        previous = device_time_us[0] if self._device_clock_us is None else self._device_clock_us
        steps = []
        for time_us in device_time_us:
            steps.append(((time_us - previous) % DEVICE_CLOCK_WRAP_US) * 1e-6)
            previous = time_us
        self._device_clock_us = previous
        return steps

    def _is_late(self, read_time: float, device_time_s: float, dt_s: float) -> bool:
        """Frames read long after the freshest ever seen (a backlog after a stall) are not published.

        read time - device time is the frame's transport delay plus a clock offset; its running
        minimum (allowed to rise at BASELINE_RECOVERY) is the freshest delay, and a frame whose delay
        exceeds it by max_frame_lag_s is old news.
        """
        offset = read_time - device_time_s
        if self._clock_offset_s is None or offset < self._clock_offset_s:
            self._clock_offset_s = offset
        else:
            self._clock_offset_s += BASELINE_RECOVERY * dt_s
        return offset - self._clock_offset_s > self.settings.max_frame_lag_s

    def _on_telemetry(self, batch: TelemetryBatch, read_s: list[float]) -> None:
        """Fuse a batch of consecutive frames; its last is the sample the sink may be given."""
        scale = self._scale
        assert scale is not None
        steps_s = self._unwrap_device_times(batch.device_time_us.tolist())
        late = False
        for read, step in zip(read_s, steps_s, strict=True):
            self._device_time_s += step
            late = self._is_late(read, self._device_time_s, step)
            self.counters.late_frames += late
        dt_s = np.array(steps_s)
        total_s = sum(steps_s)
        accel, gyro = scale.accel_m_s2(batch.imu_raw), scale.gyro_rad_s(batch.imu_raw)
        fused = self._quaternion_imus
        if fused is not None:  # these rows hold quaternions: gravity and the rate between samples
            quaternion = batch.imu_raw[:, fused.mask, :4] * QUATERNION_LSB
            for k in range(len(batch)):
                accel[k, fused.mask], gyro[k, fused.mask] = fused.convert(
                    quaternion[k], batch.imu_valid[k, fused.mask], steps_s[k]
                )
        valid = self._check_imus(batch, accel, gyro)
        self.estimator.predict_batch(accel, gyro, valid, dt_s)  # its measurement: after the sink
        attitude = self.attitude
        if attitude is not None:
            for k in range(len(batch)):
                attitude.update(accel[k, 0], gyro[k, 0], bool(valid[k, 0]), steps_s[k])
        sample = HandSample(
            index=self.samples_received,
            receive_time_ns=self._clock_ns(),
            read_time_s=read_s[-1],
            device_time_s=self._device_time_s,
            device_time_us=int(batch.device_time_us[-1]),
            pressure_pa=batch.pressure_pa[-1],
            angle_rad=self.estimator.angle_rad,
            velocity_rad_s=self.estimator.velocity_rad_s,
            accel_m_s2=accel[-1],
            gyro_rad_s=gyro[-1],
            imu_valid=valid[-1],
            status=StatusFlag(int(batch.status[-1])),
            palm_quaternion=None if attitude is None else attitude.quaternion,
        )
        self.last_sample = sample
        if sample.index % self.output_every == 0:
            # The next output frame is sent output_every periods later and can be read no sooner
            # than the freshest transport delay after that (device time + the offset baseline):
            # a frame read late must not push the wake-up past it.
            assert self._clock_offset_s is not None
            self._next_output_s = self._device_time_s + self._clock_offset_s + self.output_every * self._frame_period_s
            if not late:
                self._sink(sample)
        # After the sink, which waits for none of this: the batch's angle measurement (most of the
        # estimator's cost; the next sample has it) and the guard (a fault's vent goes out ~0.1 ms later).
        self.estimator.measure_pending()
        # Each channel's open fraction over the batch, into an average over ~1 s.
        open_ = (batch.fill_open | batch.exhaust_open).mean(axis=0)
        self.valve_activity += (open_ - self.valve_activity) * min(1.0, total_s / VALVE_ACTIVITY_TIME_CONSTANT_S)
        self._guard_hardware(batch, total_s)

    def _check_imus(self, batch: TelemetryBatch, accel: np.ndarray, gyro: np.ndarray) -> np.ndarray:
        """Valid = flagged valid by the controller and physically plausible (not saturated, not absurd)."""
        raw = batch.imu_raw
        plausible = (np.einsum("nij,nij->ni", accel, accel) < MAX_PLAUSIBLE_ACCEL_M_S2**2) & (
            np.einsum("nij,nij->ni", gyro, gyro) < MAX_PLAUSIBLE_RATE_RAD_S**2
        )
        if raw.max() >= 32767 or raw.min() <= -32767:  # rare: find the saturated samples
            saturated = ((raw >= 32767) | (raw <= -32767)).any(axis=2)
            if self._quaternion_imus is not None:
                saturated &= ~self._quaternion_imus.mask  # a unit quaternion may well reach full scale
            plausible &= ~saturated
        valid = batch.imu_valid & plausible
        if not valid.all():
            self.counters.invalid_imu_samples += (~batch.imu_valid).sum(axis=0)
            self.counters.implausible_imu_samples += (batch.imu_valid & ~plausible).sum(axis=0)
        return valid

    def _guard_hardware(self, batch: TelemetryBatch, dt_s: float) -> None:
        """Overpressure in any frame, or a chamber that does not follow a steady setpoint, is a hardware fault."""
        if not self.enabled:
            return
        over = (batch.pressure_pa > self.settings.limits.max_pa + OVERPRESSURE_MARGIN_PA).any(axis=0)
        flags = batch.status_any()
        if over.any() or StatusFlag.OVERPRESSURE in flags:
            self.counters.overpressure_vents += 1
            self._latch_fault(f"overpressure on channels {np.flatnonzero(over).tolist()}")
            return
        if StatusFlag.WATCHDOG_VENTED in flags:  # the controller holds 0 Pa until a command clears it:
            self._closest_pa[:] = np.inf  # not following the setpoints is its doing, not a valve's
            self._off_setpoint_s[:] = 0.0
            return
        # Far from a steady setpoint and not getting closer: a line that is merely slow (a large
        # volume venting toward vacuum) keeps improving, a stuck valve does not. A channel whose
        # setpoint moved (a ramp, the slew limiter) starts over.
        steady = self.setpoint_pa == self._guarded_setpoint_pa
        self._guarded_setpoint_pa = self.setpoint_pa.copy()
        error = np.abs(batch.pressure_pa[-1] - self.setpoint_pa)
        off = steady & (error > self.settings.tracking_fault_pa)
        closer = error < self._closest_pa - TRACKING_PROGRESS_PA
        self._closest_pa = np.where(off, np.where(closer, error, self._closest_pa), np.inf)
        self._off_setpoint_s = np.where(off & ~closer, self._off_setpoint_s + dt_s, 0.0)
        stuck = self._off_setpoint_s > self.settings.tracking_fault_s
        if stuck.any():
            self.counters.tracking_faults += 1
            self._off_setpoint_s[:] = 0.0
            self._latch_fault(f"channels {np.flatnonzero(stuck).tolist()} do not follow their setpoints (stuck valve?)")

    def _latch_fault(self, reason: str) -> None:
        self.fault = reason
        self._on_error(f"{reason}: venting every chamber; commands refused until the enable service is called")
        self.estop()


def _above_the_other_threads_if_realtime() -> None:
    """Under a real-time process (``chrt -f``), run the calling thread one priority level above the
    process's other threads, so the executor's and DDS's threads never hold it off a core. They
    still cannot be preempted by ordinary processes while they hold the GIL it waits for."""
    policy = os.sched_getscheduler(0)
    if policy in (os.SCHED_FIFO, os.SCHED_RR):
        priority = min(os.sched_getparam(0).sched_priority + 1, os.sched_get_priority_max(policy))
        os.sched_setscheduler(0, policy, os.sched_param(priority))
