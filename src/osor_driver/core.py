"""The driver's logic as a synchronous step: received bytes and the time in; bytes to write,
samples to publish and events out.

:class:`DriverCore` has no thread, no clock and no port. The runner (``runner.py``) reads the port,
calls :meth:`DriverCore.step` with what it read and the monotonic time, writes what the step
returns and publishes its samples. Tests drive the same calls against the simulated firmware in
simulated time. The core is not thread safe: the runner serialises every call.

Link states::

    CLOSED --port_opened--> HANDSHAKING --HELLO_ACK--> CONNECTED
                                 |                         | silence, "no session", an I/O error
                                 +--- no HELLO_ACK ----> LOST --backoff, port_opened--> HANDSHAKING
    any state --close()--> (vent, wait until the chambers read ~0 Pa) --> CLOSED

Safety, in depth:

* the controller vents on every handshake (start and reconnect); the driver then holds 0 Pa until
  a new command arrives;
* commands are validated, clamped to per-chamber limits and slew-limited before they are sent;
* an e-stop vents everything and latches: commands are refused until ``enable(True)``;
* a hardware fault (``guard.py``: an overpressure, or a chamber that does not follow a steady
  setpoint) vents everything and latches the e-stop;
* IMUs that are stale, implausible or frozen are not fused, and the joints they measure are
  published as unknown (``imu_health.py``);
* on link loss the driver sends a vent, marks its outputs stale, reconnects with backoff and
  re-handshakes; a controller that lost its session (NACK "no session") is re-handshaken at once;
* :meth:`DriverCore.close` vents and waits for the chambers to empty on every exit.

The step does only the work an output needs. Frames are decoded and fused in batches that end at
each sample published (every ``output_every``-th frame, and every frame the controller streams at
its idle rate while the hand is at rest; at most MAX_BATCH_S), because numpy's
per-call cost dominates at one frame. After an output the step tells the runner to rest until just
before the next output frame can arrive (``rest_until_s``), so the frames in between are read in
one go. The batch's angle measurement, most of the estimator's cost, is left for
:meth:`DriverCore.finish`, which the runner calls after publishing (or the next step does).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum, StrEnum

import numpy as np

from osor_estimator import EstimatorSettings, HingeFilter, JointFrames
from osor_estimator.palm_attitude import PalmAttitude
from osor_estimator.quaternion_imus import QuaternionImus
from osor_kinematics import HandKinematics
from osor_msgs_py.layout import IMU_NAMES, JOINT_NAMES, NUM_CHAMBERS, NUM_IMUS
from osor_protocol.errors import MessageError
from osor_protocol.frames import SEQ_MODULO, DecoderStats, Frame, FrameDecoder, encode_frame
from osor_protocol.messages import (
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
    TelemetryBatch,
    TelemetryPayload,
    TelemetryScale,
    Vent,
)

from .commands import CommandError, PressureLimits, SlewLimiter, ValidatedCommand, validate_command
from .freshness import advance_baseline, is_late, late_since, resync_due, unwrap_steps
from .guard import ChamberWatch, FaultKind, GuardSettings, fault_beyond_controller, watch_chambers
from .imu_health import ImuHealth, ImuHealthSettings

ALL_CHANNELS = (1 << NUM_CHAMBERS) - 1
VENTED_BELOW_PA = 2_000.0  # twice the controller's regulation deadband
VENT_SETTLE_S = 0.1  # the chambers must stay vented this long before the port closes
HELLO_INTERVAL_S = 0.25  # HELLO is repeated this often until the controller answers
MAX_BATCH_S = 0.005  # frames are fused in batches at most this long
# After an output the runner rests until this many frame periods before the next one can arrive:
# two wake-ups per output instead of one per frame, while the output frame is still read the
# moment it arrives.
REST_MARGIN_FRAMES = 0.6
RECONNECT_REPORT_EVERY = 10  # of consecutive failed reconnects, the first and every n-th is reported
# The slower checks (a chamber not following its setpoint within a second, leaks, the hinge residuals'
# 50-ms average) run this often, not on every batch; a reading beyond the controller's maximum, or
# its OVERPRESSURE flag, is looked for in every frame.
SLOW_CHECKS_PERIOD_S = 0.02


class LinkState(StrEnum):
    CLOSED = "closed"
    HANDSHAKING = "handshaking"
    CONNECTED = "connected"
    LOST = "lost"


class Level(IntEnum):
    """How an event is logged (the values are Python logging's)."""

    DEBUG = 10
    INFO = 20
    WARNING = 30
    ERROR = 40


@dataclass(frozen=True)
class Event:
    level: Level
    message: str


@dataclass(frozen=True)
class HandSample:
    """Everything one telemetry frame tells, in SI units and contract order.

    Joint angles and rates are NaN where ``joint_valid`` is False: an IMU of the joint is faulty,
    its hinge is inconsistent, or its estimate is too uncertain to be called a measurement."""

    index: int  # the frame's number among all received (DriverCore.samples_received), for decimation
    stamp_ns: int  # host clock (the publisher's clock) when the frame was read
    read_time_s: float  # monotonic time the bytes were read, for latency measurement
    device_time_s: float  # controller clock, unwrapped
    device_time_us: int  # controller clock as sent (wraps at 2**32), to match controller-side logs
    pressure_pa: np.ndarray
    angle_rad: np.ndarray
    velocity_rad_s: np.ndarray
    joint_valid: np.ndarray
    accel_m_s2: np.ndarray
    gyro_rad_s: np.ndarray
    imu_valid: np.ndarray  # accepted: flagged valid, plausible, and the IMU is not faulty
    status: StatusFlag  # IDLE: the hand is at rest and the controller streams at its idle rate
    palm_quaternion: np.ndarray | None = None  # world from palm-base sensor, if orientations are fused


@dataclass(frozen=True)
class DriverSettings:
    heartbeat_period_s: float = 0.1
    handshake_timeout_s: float = 2.0
    vent_timeout_s: float = 5.0  # the simulated lines vent from -50 kPa in about 0.1 s
    stale_after_s: float = 0.1  # telemetry this late (past a hand at rest's idle period): outputs are stale
    link_timeout_s: float = 1.0  # no telemetry for this long: the link is lost, reconnect
    max_frame_lag_s: float = 0.05  # a frame this much older than the freshest seen is not published
    reconnect_backoff_s: tuple[float, float] = (0.1, 2.0)  # first and longest wait between attempts
    setpoint_period_s: float = 0.01  # setpoints stream at this period while slewing
    idle_telemetry_rate_hz: int = 10  # asked of the controller for a hand at rest; 0: the full rate always
    idle_after_s: float = 0.5  # ... once it has been at rest this long
    slew_pa_per_s: float = 1_000_000.0  # per chamber
    start_enabled: bool = True  # False: refuse commands until enable(True)
    limits: PressureLimits = field(default_factory=PressureLimits.uniform)
    guard: GuardSettings = field(default_factory=GuardSettings)
    imu_health: ImuHealthSettings = field(default_factory=ImuHealthSettings)
    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)
    fuse_orientations: bool = False  # also track the palm's attitude, for every IMU's orientation
    absent_imus: tuple[int, ...] = ()  # IMUs not fitted: never fused, never faulty; their joints unknown


@dataclass
class DriverCounters:
    """What went wrong, and how often; shown on /diagnostics."""

    link_losses: int = 0
    reconnects: int = 0
    reconnect_failures: int = 0
    late_frames: int = 0  # decoded but not published: older than max_frame_lag_s
    clock_resyncs: int = 0  # frames late for longer than a backlog lasts: the device clock stepped or drifted
    overpressure_vents: int = 0
    tracking_faults: int = 0
    estops: int = 0
    commands_rejected: int = 0
    message_errors: int = 0  # well-framed messages that did not decode
    frames_lost: int = 0  # gaps in the controller's sequence numbers within a session
    nacks: int = 0
    frames_sent: int = 0


@dataclass
class StepResult:
    """What one call of the core asks of the runner."""

    to_write: bytearray = field(default_factory=bytearray)  # write these bytes, in this order
    samples: list[HandSample] = field(default_factory=list)  # publish these
    events: list[Event] = field(default_factory=list)  # log these
    setpoints_pa: np.ndarray | None = None  # the setpoints now in force on the controller, if they changed
    refusal: str | None = None  # why commands are now refused ("" : accepted again), if that changed
    close_port: bool = False  # after writing, close the port
    rest_until_s: float = 0.0  # the runner may sleep, without reading, until then


class DriverCore:
    """The driver's state and decisions. Every method takes the time; none reads a clock."""

    def __init__(
        self,
        frames: JointFrames,
        kinematics: HandKinematics,
        settings: DriverSettings = DriverSettings(),
    ) -> None:
        self.settings = settings
        self.frames = frames
        self.kinematics = kinematics
        self.codec = Codec(NUM_CHAMBERS, NUM_IMUS)
        self.decoder_stats = DecoderStats()
        self._decoder = FrameDecoder(self.decoder_stats)
        self.counters = DriverCounters()
        self.state = LinkState.CLOSED
        self.enabled = settings.start_enabled
        self.closing = False
        self.vented = False  # confirmed on close: every chamber read ~0 Pa for VENT_SETTLE_S
        self.fault = ""  # the last hardware fault that latched the e-stop
        self.last_error = ""  # the last reason the link failed or a handshake was refused
        self.stale = True
        self.hello: HelloAck | None = None
        self.last_status: Status | None = None
        self.last_nack: Nack | None = None
        self.last_sample: HandSample | None = None
        self.last_command: ValidatedCommand = validate_command(np.zeros(NUM_CHAMBERS), settings.limits)
        self.samples_received = 0
        self.output_every = 1
        self.target_pa = np.zeros(NUM_CHAMBERS)  # what the user asked for (clamped)
        self.setpoint_pa = np.zeros(NUM_CHAMBERS)  # what was last sent (slew-limited)
        self.in_force_pa = np.zeros(NUM_CHAMBERS)  # what the controller regulates to now
        self.watch = ChamberWatch.start()
        self.reconnect_at_s = 0.0
        self._slew = SlewLimiter(np.full(NUM_CHAMBERS, settings.slew_pa_per_s))
        self._backoff_s = settings.reconnect_backoff_s[0]
        self._scale: TelemetryScale | None = None
        self._quaternion_imus: QuaternionImus | None = None
        self._max_batch = 1
        self._frame_period_s = 0.001
        self._tx_seq = 0
        self._refusal = self.refusal()
        self.estimator = self._new_estimator()
        self.imu_health = ImuHealth(frames, settings=settings.imu_health, absent_imus=settings.absent_imus)
        self.attitude = PalmAttitude(kinematics) if settings.fuse_orientations else None
        idle_hz = settings.idle_telemetry_rate_hz
        # How far apart an idle hand's frames are due; 0 with no idle rate asked, so a controller
        # that reports IDLE unasked is judged at its full rate.
        self._asked_idle_period_s = 1.0 / idle_hz if idle_hz else 0.0
        self._reset_session(0.0)

    def _reset_session(self, now_s: float) -> None:
        self._rx_seq: int | None = None
        self._handshake_deadline_s = now_s + self.settings.handshake_timeout_s
        self._next_hello_s = now_s
        self._last_telemetry_s = now_s
        self._idle_period_s = 0.0  # between frames beyond the full rate's: the idle rate's period while idle
        self._next_heartbeat_s = now_s
        self._next_setpoint_s = now_s
        self._no_session = False
        self._watchdog_vented = False
        self._device_clock_us: int | None = None
        self._device_time_s = 0.0
        self._baseline_s: float | None = None
        self._late_since_s: float | None = None
        self._pending: list[bytes] = []  # telemetry payloads not decoded yet ...
        self._pending_read_s: list[float] = []  # ... and when each was read
        self._next_output_s: float | None = None  # earliest the next output frame can be read
        self._vent_deadline_s = np.inf
        self._vented_since_s: float | None = None
        self._since_slow_checks_s = 0.0
        self._faulty_imus = np.zeros(NUM_IMUS, dtype=bool)  # as last reported

    # ---- the link ------------------------------------------------------------------------------------

    def port_opened(self, now_s: float) -> StepResult:
        """The runner opened the port: say HELLO (the controller answers HELLO_ACK and vents)."""
        out = StepResult()
        self._decoder = FrameDecoder(self.decoder_stats)  # a partial frame from before is meaningless now
        self.state = LinkState.HANDSHAKING
        self._reset_session(now_s)
        self._handshake(now_s, out)
        return self._done(out)

    def port_open_failed(self, reason: str, now_s: float) -> StepResult:
        """The runner could not open the port: try again after the backoff."""
        out = StepResult()
        self.counters.reconnect_failures += 1
        self.last_error = reason
        failures = self.counters.reconnect_failures
        if failures == 1 or failures % RECONNECT_REPORT_EVERY == 0:
            out.events.append(Event(Level.WARNING, f"reconnect failed ({failures}x): {reason}"))
        self._schedule_reconnect(now_s)
        return self._done(out)

    def link_failed(self, reason: str, now_s: float) -> StepResult:
        """The port failed (an I/O error): the link is lost."""
        out = StepResult()
        if self.state in (LinkState.CONNECTED, LinkState.HANDSHAKING):
            self._lose(reason, now_s, out)
        return self._done(out)

    def close(self, now_s: float) -> StepResult:
        """Begin the shutdown: vent, and close the port once the chambers read ~0 Pa (or at the vent
        timeout); from now on no command may pressurise the hand."""
        out = StepResult()
        self.closing = True
        if self.state is LinkState.CONNECTED:
            self._vent(out)
            self._vent_deadline_s = now_s + self.settings.vent_timeout_s
        elif self.state is not LinkState.CLOSED:
            self.state = LinkState.CLOSED
            out.close_port = True
        return self._done(out)

    # ---- commands ------------------------------------------------------------------------------------

    def refusal(self) -> str:
        """Why commands are refused now; empty while they are accepted."""
        if self.closing:
            return "the driver is shutting down and venting"
        if not self.enabled:
            cause = f" after a fault ({self.fault})" if self.fault else ""
            return f"e-stop latched{cause}: call the enable service with true before commanding"
        if self.state is not LinkState.CONNECTED:
            return f"no controller (link {self.state.value})"
        return ""

    def command(self, pressure_pa: np.ndarray, now_s: float) -> tuple[ValidatedCommand, StepResult]:
        """Validate and clamp 12 targets; the first slew step is written at once. Raises CommandError."""
        refusal = self.refusal()
        try:
            if refusal:
                raise CommandError(f"command refused: {refusal}")
            command = validate_command(pressure_pa, self.settings.limits)
        except CommandError:
            self.counters.commands_rejected += 1
            raise
        out = StepResult()
        if self._watchdog_vented:  # a new command after the controller's watchdog vent: the host is back
            out.events.append(Event(Level.INFO, "clearing the controller's watchdog vent for a new command"))
            self._send(ClearFaults(), out)
            self.setpoint_pa = np.zeros(NUM_CHAMBERS)  # the controller vented: the slew starts at 0 Pa
        self.target_pa = command.pressure_pa
        self.last_command = command
        self._next_setpoint_s = now_s
        if not np.array_equal(self.setpoint_pa, self.target_pa):
            self._step_setpoint(now_s, out)
        return command, self._done(out)

    def estop(self, now_s: float) -> StepResult:
        """Vent everything and refuse commands until enable(True)."""
        out = StepResult()
        self._estop(out)
        return self._done(out)

    def enable(self, on: bool, now_s: float) -> StepResult:
        """Release (True) or engage (False) the e-stop latch; releasing also clears a latched fault."""
        out = StepResult()
        if on:
            self.enabled, self.fault = True, ""
        else:
            self._estop(out)
        return self._done(out)

    def reconfigure(self, settings: DriverSettings) -> None:
        """Apply new limits and slew rate at run time: a held target beyond a new limit is clamped to
        it and the setpoint slews there (the guard lets the chamber come down). Other settings take
        effect on the next session."""
        self._slew = SlewLimiter(np.full(NUM_CHAMBERS, settings.slew_pa_per_s))
        self.settings = settings
        self.target_pa = np.clip(self.target_pa, settings.limits.min_pa, settings.limits.max_pa)

    def set_output_every(self, every: int) -> None:
        """Hand over every ``every``-th sample only (the fastest output's decimation); between them
        frames are fused in batches, which is most of what makes 1 kHz telemetry cheap."""
        if every < 1:
            raise ValueError(f"output_every must be >= 1, got {every}")
        self.output_every = every

    def is_vented(self) -> bool:
        sample = self.last_sample
        return sample is not None and bool(np.all(np.abs(sample.pressure_pa) < VENTED_BELOW_PA))

    # ---- the step ------------------------------------------------------------------------------------

    def step(self, received: bytes, now_s: float, stamp_ns: int | None = None) -> StepResult:
        """Handle ``received`` (read at ``now_s``, host clock ``stamp_ns``), check freshness, stream
        setpoints or a heartbeat, and say how long the runner may rest."""
        out = StepResult()
        self.finish()
        if self.state in (LinkState.CLOSED, LinkState.LOST):
            return self._done(out)
        stamp = round(now_s * 1e9) if stamp_ns is None else stamp_ns
        for frame in self._decoder.feed(received) if received else ():
            self._receive(frame, now_s, stamp, out)
            if self.state is not LinkState.CONNECTED and self.state is not LinkState.HANDSHAKING:
                return self._done(out)
        if self.state is LinkState.HANDSHAKING:
            self._handshake(now_s, out)
        elif self.state is LinkState.CONNECTED:
            self._keep_alive(now_s, out)
        return self._done(out)

    def finish(self) -> None:
        """Complete what the last step deferred: the last batch's angle measurement."""
        self.estimator.measure_pending()

    def _receive(self, frame: Frame, now_s: float, stamp_ns: int, out: StepResult) -> None:
        msg_type, seq, payload = frame.msg_type, frame.seq, frame.payload
        if self.state is LinkState.HANDSHAKING:
            if msg_type == MsgType.HELLO_ACK:  # anything else is from before the session
                try:
                    ack = self.codec.decode(msg_type, payload)
                except MessageError:
                    self.counters.message_errors += 1
                    return
                self._on_hello_ack(ack, now_s, out)
                self._rx_seq = seq
            return
        if self._rx_seq is not None:
            gap = (seq - self._rx_seq - 1) % SEQ_MODULO
            # A jump back (more than half the sequence space) is the controller's counter restarting
            # after a reset, not 60,000 frames lost: the link timeout ends a session long before.
            self.counters.frames_lost += gap if gap < SEQ_MODULO // 2 else 0
        self._rx_seq = seq
        try:
            message = self.codec.decode_lazily(msg_type, payload)
        except MessageError:
            self.counters.message_errors += 1
            return
        if isinstance(message, TelemetryPayload):
            self._pending.append(message.payload)
            self._pending_read_s.append(now_s)
            self._last_telemetry_s = now_s
            self.samples_received += 1
            idle = bool(self.codec.telemetry_status(message.payload) & StatusFlag.IDLE)
            self._idle_period_s = self._asked_idle_period_s if idle else 0.0
            if idle or self.samples_received % self.output_every == 0 or len(self._pending) >= self._max_batch:
                self._fuse(stamp_ns, out)
        elif isinstance(message, Status):
            self.last_status = message
        elif isinstance(message, Nack):
            self.counters.nacks += 1
            self.last_nack = message
            if message.reason is NackReason.NO_SESSION:
                self._no_session = True
            elif message.rejected_type == MsgType.IDLE_TELEMETRY:
                out.events.append(
                    Event(
                        Level.INFO,
                        f"the controller streams at its full rate only (idle telemetry: {message.reason.name})",
                    )
                )

    def _keep_alive(self, now_s: float, out: StepResult) -> None:
        if self._no_session:
            self._lose("the controller has no session (it was reset); re-handshaking", now_s, out, at_once=True)
            return
        silent_s = now_s - self._last_telemetry_s
        self.stale = silent_s > self.settings.stale_after_s + self._idle_period_s  # late past its due time
        if silent_s > self.settings.link_timeout_s:
            self._lose(f"no telemetry for {silent_s:.2f} s", now_s, out)
            return
        if self.closing and self._vent_confirmed(now_s, out):
            return
        slewing = not np.array_equal(self.setpoint_pa, self.target_pa)
        if slewing and now_s >= self._next_setpoint_s:
            self._step_setpoint(now_s, out)
        elif now_s >= self._next_heartbeat_s:
            self._send(Heartbeat(), out)
            self._next_heartbeat_s = now_s + self.settings.heartbeat_period_s
        out.rest_until_s = self._rest_until(slewing)

    def _rest_until(self, slewing: bool) -> float:
        """After an output: REST_MARGIN_FRAMES before the next can arrive, or when a setpoint step or a
        heartbeat is due; 0 (no rest) otherwise."""
        due_s, self._next_output_s = self._next_output_s, None
        if due_s is None or self.output_every <= REST_MARGIN_FRAMES + 1:
            return 0.0
        wake_s = min(due_s - REST_MARGIN_FRAMES * self._frame_period_s, self._next_heartbeat_s)
        return min(wake_s, self._next_setpoint_s) if slewing else wake_s

    def _vent_confirmed(self, now_s: float, out: StepResult) -> bool:
        """While closing: True (and CLOSED) once vented for VENT_SETTLE_S or at the vent timeout."""
        if not self.is_vented():
            self._vented_since_s = None
        elif self._vented_since_s is None:
            self._vented_since_s = now_s
        elif now_s - self._vented_since_s >= VENT_SETTLE_S:
            self.vented = True
            out.events.append(Event(Level.INFO, "chambers vented"))
            self._end(out)
            return True
        if now_s >= self._vent_deadline_s:
            out.events.append(
                Event(Level.ERROR, f"venting could not be confirmed within {self.settings.vent_timeout_s} s")
            )
            self._end(out)
            return True
        return False

    def _end(self, out: StepResult) -> None:
        self.state = LinkState.CLOSED
        self.stale = True
        out.close_port = True

    # ---- handshake and session -----------------------------------------------------------------------

    def _handshake(self, now_s: float, out: StepResult) -> None:
        if now_s >= self._handshake_deadline_s:
            self._fail(f"no HELLO_ACK within {self.settings.handshake_timeout_s} s", now_s, out)
        elif now_s >= self._next_hello_s:
            self._send(Hello(PROTOCOL_VERSION), out)
            self._next_hello_s = now_s + HELLO_INTERVAL_S

    def _on_hello_ack(self, ack: HelloAck, now_s: float, out: StepResult) -> None:
        refused = _incompatibility(ack, self.settings)
        if refused:
            self._fail(refused, now_s, out)
            return
        self.hello, self._scale = ack, TelemetryScale.from_hello(ack)
        mask = (ack.quaternion_imu_mask >> np.arange(NUM_IMUS)) & 1 == 1
        self._quaternion_imus = QuaternionImus(mask) if mask.any() else None
        self._max_batch = max(1, round(ack.telemetry_rate_hz * MAX_BATCH_S))
        self._frame_period_s = 1.0 / max(ack.telemetry_rate_hz, 1)
        reconnected = self.counters.link_losses > 0 or self.counters.reconnect_failures > 0
        self.state = LinkState.CONNECTED
        self.target_pa = np.zeros(NUM_CHAMBERS)
        self.setpoint_pa = np.zeros(NUM_CHAMBERS)
        self.in_force_pa = np.zeros(NUM_CHAMBERS)  # the controller vented on HELLO
        out.setpoints_pa = self.in_force_pa.copy()
        self.last_command = validate_command(np.zeros(NUM_CHAMBERS), self.settings.limits)
        self.estimator = self._new_estimator()
        self.imu_health = ImuHealth(self.frames, mask, self.settings.imu_health, self.settings.absent_imus)
        if self.attitude is not None:
            self.attitude = PalmAttitude(self.kinematics)
        self.watch = ChamberWatch.start()
        self._backoff_s = self.settings.reconnect_backoff_s[0]
        self._reset_session(now_s)
        if self.settings.idle_telemetry_rate_hz:
            self._send(
                IdleTelemetry(self.settings.idle_telemetry_rate_hz, round(self.settings.idle_after_s * 1e3)), out
            )
        if reconnected:
            self.counters.reconnects += 1
            out.events.append(
                Event(Level.INFO, "reconnected; the controller vented on the handshake and holds 0 Pa until a command")
            )

    def _fail(self, reason: str, now_s: float, out: StepResult) -> None:
        """The handshake failed or was refused: close the port and try again after the backoff."""
        self.last_error = reason
        out.events.append(Event(Level.ERROR, reason))
        self.state = LinkState.LOST
        out.close_port = True
        if self.closing:
            self.state = LinkState.CLOSED
        else:
            self._schedule_reconnect(now_s)

    def _lose(self, reason: str, now_s: float, out: StepResult, *, at_once: bool = False) -> None:
        """Vent (if the port still takes it), close, mark the outputs stale, reconnect after the backoff."""
        self.last_error = reason
        self._vent(out)
        self.state = LinkState.LOST
        self.stale = True
        self.counters.link_losses += 1
        out.close_port = True
        if self.closing:
            out.events.append(Event(Level.ERROR, f"serial link lost while venting: {reason}"))
            self.state = LinkState.CLOSED
            return
        out.events.append(
            Event(
                Level.ERROR,
                f"serial link lost: {reason}; vent sent (or the controller's watchdog vents); "
                "outputs stale; reconnecting",
            )
        )
        self._schedule_reconnect(now_s, at_once=at_once)

    def _schedule_reconnect(self, now_s: float, *, at_once: bool = False) -> None:
        self.reconnect_at_s = now_s if at_once else now_s + self._backoff_s
        if not at_once:
            self._backoff_s = min(2 * self._backoff_s, self.settings.reconnect_backoff_s[1])

    def _new_estimator(self) -> HingeFilter:
        """A fresh estimator; with a session, its saturation limits are the controller's full scales."""
        absent = np.zeros(NUM_IMUS, dtype=bool)
        absent[list(self.settings.absent_imus)] = True
        if self._scale is None:
            return HingeFilter(self.frames, self.settings.estimator, absent_imus=absent)
        full_scale = (32767 * self._scale.accel_lsb_m_s2, 32767 * self._scale.gyro_lsb_rad_s)
        fused = None if self._quaternion_imus is None else self._quaternion_imus.mask
        return HingeFilter(
            self.frames, self.settings.estimator, full_scale=full_scale, gravity_only_imus=fused, absent_imus=absent
        )

    # ---- setpoints -----------------------------------------------------------------------------------

    def _step_setpoint(self, now_s: float, out: StepResult) -> None:
        """Send the next slew-limited step toward the target."""
        period_s = self.settings.setpoint_period_s
        self.setpoint_pa = self._slew.step(self.setpoint_pa, self.target_pa, period_s)
        self._send(Setpoints(self.setpoint_pa), out)
        self.in_force_pa = self.setpoint_pa
        out.setpoints_pa = self.setpoint_pa
        self._next_setpoint_s = now_s + period_s
        self._next_heartbeat_s = now_s + self.settings.heartbeat_period_s

    def _vent(self, out: StepResult) -> None:
        """Every chamber to 0 Pa gauge, at once (no slew limit)."""
        self.target_pa = np.zeros(NUM_CHAMBERS)
        self.setpoint_pa = np.zeros(NUM_CHAMBERS)
        self.in_force_pa = self.setpoint_pa
        out.setpoints_pa = self.setpoint_pa
        self.last_command = validate_command(np.zeros(NUM_CHAMBERS), self.settings.limits)
        self._send(Vent(ALL_CHANNELS), out)

    def _estop(self, out: StepResult) -> None:
        self.enabled = False
        self.counters.estops += 1
        if self.state is LinkState.CONNECTED:
            self._vent(out)

    def _send(self, message: Message, out: StepResult) -> None:
        msg_type, payload = self.codec.encode(message)
        self._tx_seq = (self._tx_seq + 1) % SEQ_MODULO
        out.to_write += encode_frame(msg_type, self._tx_seq, payload)
        self.counters.frames_sent += 1

    def _done(self, out: StepResult) -> StepResult:
        refusal = self.refusal()
        if refusal != self._refusal:
            self._refusal = out.refusal = refusal
        return out

    # ---- telemetry -----------------------------------------------------------------------------------

    def _fuse(self, stamp_ns: int, out: StepResult) -> None:
        """Decode and fuse the pending frames; the last of them is the sample that may be published."""
        batch = self.codec.decode_telemetry_batch(self._pending)
        read_s = self._pending_read_s
        self._pending, self._pending_read_s = [], []
        self.estimator.measure_pending()  # the previous batch's, if the runner has not finished it
        device_us = batch.device_time_us.tolist()
        steps_s = unwrap_steps(self._device_clock_us, device_us)
        self._device_clock_us = device_us[-1]
        late = False
        max_lag_s = self.settings.max_frame_lag_s
        for read, step in zip(read_s, steps_s, strict=True):
            self._device_time_s += step
            self._baseline_s = advance_baseline(self._baseline_s, read, self._device_time_s, step)
            late = is_late(self._baseline_s, read, self._device_time_s, max_lag_s)
            self._late_since_s = late_since(self._late_since_s, late, read)
            if resync_due(self._late_since_s, read):
                self._resync_clock(read, out)
                late = False
            self.counters.late_frames += late
        dt_s = np.array(steps_s)
        total_s = sum(steps_s)
        accel, gyro, accepted = self._imu_samples(batch, steps_s, dt_s)
        self.estimator.predict_batch(accel, gyro, accepted, dt_s)  # its measurement: in finish()
        attitude = self.attitude
        if attitude is not None:
            for k in range(len(batch)):
                attitude.update(accel[k, 0], gyro[k, 0], bool(accepted[k, 0]), steps_s[k])
        health = self.imu_health
        self._since_slow_checks_s += total_s
        slow_checks_due = self._since_slow_checks_s >= SLOW_CHECKS_PERIOD_S
        if slow_checks_due:
            health.check_hinges(accel[-1], gyro[-1], accepted[-1], self.estimator.angle_rad, self._since_slow_checks_s)
        joint_valid = health.joint_valid(self.estimator.angle_std_rad)
        if health.faulty.any() or self._faulty_imus.any():
            self._report_imu_changes(out)
        angle, velocity = self.estimator.angle_rad, self.estimator.velocity_rad_s
        if not joint_valid.all():
            angle, velocity = np.where(joint_valid, angle, np.nan), np.where(joint_valid, velocity, np.nan)
        status = StatusFlag(int(batch.status[-1]))
        sample = HandSample(
            index=self.samples_received,
            stamp_ns=stamp_ns,
            read_time_s=read_s[-1],
            device_time_s=self._device_time_s,
            device_time_us=device_us[-1],
            pressure_pa=batch.pressure_pa[-1],
            angle_rad=angle,
            velocity_rad_s=velocity,
            joint_valid=joint_valid,
            accel_m_s2=accel[-1],
            gyro_rad_s=gyro[-1],
            imu_valid=accepted[-1],
            status=status,
            palm_quaternion=None if attitude is None else attitude.quaternion,
        )
        self.last_sample = sample
        if sample.index % self.output_every == 0 or StatusFlag.IDLE in status:
            # The next output frame is sent output_every periods later and can be read no sooner than
            # the freshest delay after that: a frame read late must not push the rest past it.
            assert self._baseline_s is not None
            self._next_output_s = self._device_time_s + self._baseline_s + self.output_every * self._frame_period_s
            if not late:
                out.samples.append(sample)
        self._follow_controller(status, out)
        self._guard(batch, self._since_slow_checks_s if slow_checks_due else None, out)
        if slow_checks_due:
            self._since_slow_checks_s = 0.0

    def _resync_clock(self, read_s: float, out: StepResult) -> None:
        lag_s = read_s - self._device_time_s - self._baseline_s
        self._baseline_s, self._late_since_s = read_s - self._device_time_s, None
        self.counters.clock_resyncs += 1
        out.events.append(
            Event(Level.WARNING, f"controller clock {lag_s * 1e3:.0f} ms behind its earlier pace: resynchronised")
        )

    def _report_imu_changes(self, out: StepResult) -> None:
        """One event when an IMU turns faulty (with the cause and the joints it leaves unknown), one
        when it is trusted again."""
        health = self.imu_health
        new, back = health.faulty & ~self._faulty_imus, self._faulty_imus & ~health.faulty
        self._faulty_imus = health.faulty.copy()
        for imu in np.flatnonzero(new).tolist():
            cause = [
                kind
                for kind, mask in (
                    ("stale", health.stale),
                    ("implausible", health.implausible),
                    ("frozen", health.frozen),
                )
                if mask[imu]
            ]
            joints = [JOINT_NAMES[j] for j in self.frames.joints_of(imu)]
            out.events.append(
                Event(
                    Level.WARNING,
                    f"IMU {IMU_NAMES[imu]} is {', '.join(cause)}: not fused; unknown: {', '.join(joints)}",
                )
            )
        for imu in np.flatnonzero(back).tolist():
            out.events.append(Event(Level.INFO, f"IMU {IMU_NAMES[imu]} is trusted again"))

    def _imu_samples(
        self, batch: TelemetryBatch, steps_s: list[float], dt_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Specific force and rate (n, 13, 3) in SI, and which samples to fuse (n, 13)."""
        scale = self._scale
        assert scale is not None
        accel, gyro = scale.accel_m_s2(batch.imu_raw), scale.gyro_rad_s(batch.imu_raw)
        fused = self._quaternion_imus
        if fused is not None:  # these rows hold quaternions: gravity and the rate between samples
            quaternion = batch.imu_raw[:, fused.mask, :4] * QUATERNION_LSB
            for k in range(len(batch)):
                accel[k, fused.mask], gyro[k, fused.mask] = fused.convert(
                    quaternion[k], batch.imu_valid[k, fused.mask], steps_s[k]
                )
        accepted = self.imu_health.screen(batch.imu_raw, accel, gyro, batch.imu_valid, dt_s)
        return accel, gyro, accepted

    def _follow_controller(self, status: StatusFlag, out: StepResult) -> None:
        """The controller's own vent on its watchdog: its setpoints are 0 Pa until a command clears it."""
        vented = StatusFlag.WATCHDOG_VENTED in status
        if vented and not self._watchdog_vented:
            out.events.append(
                Event(
                    Level.WARNING,
                    "the controller's watchdog vented the hand (no host message in time); "
                    "it holds 0 Pa until a command",
                )
            )
            self.in_force_pa = np.zeros(NUM_CHAMBERS)
            out.setpoints_pa = self.in_force_pa
        self._watchdog_vented = vented

    def _guard(self, batch: TelemetryBatch, watch_s: float | None, out: StepResult) -> None:
        """Every batch: a reading beyond the controller's maximum, or its flag. With ``watch_s`` (the
        time since the last watch), also the chambers' watch: setpoints followed, limits, leaks."""
        assert self.hello is not None
        overpressure_flag = StatusFlag.OVERPRESSURE in batch.status_any()
        controller_max_pa = float(self.hello.max_pressure_pa)
        if watch_s is None:
            fault = fault_beyond_controller(batch.pressure_pa, controller_max_pa, overpressure_flag)
        else:
            self.watch, fault = watch_chambers(
                self.watch,
                batch.pressure_pa,
                batch.fill_open | batch.exhaust_open,
                setpoint_pa=self.in_force_pa,
                limits=self.settings.limits,
                controller_max_pa=controller_max_pa,
                overpressure_flag=overpressure_flag,
                dt_s=watch_s,
                settings=self.settings.guard,
            )
        if fault is None or not self.enabled or self.closing:
            return
        if fault.kind is FaultKind.OVERPRESSURE:
            self.counters.overpressure_vents += 1
        else:
            self.counters.tracking_faults += 1
        self.fault = fault.message
        out.events.append(Event(Level.ERROR, f"{fault.message}: venting every chamber; commands refused until enabled"))
        self._estop(out)


def _incompatibility(ack: HelloAck, settings: DriverSettings) -> str:
    """Why this driver must not work with the controller that sent ``ack``; empty if it may."""
    if ack.protocol_version != PROTOCOL_VERSION:
        return f"controller speaks protocol v{ack.protocol_version}, this driver v{PROTOCOL_VERSION}"
    if (ack.num_channels, ack.num_imus) != (NUM_CHAMBERS, NUM_IMUS):
        return (
            f"controller reports {ack.num_channels} channels and {ack.num_imus} IMUs; "
            f"the OSOR hand has {NUM_CHAMBERS} and {NUM_IMUS}"
        )
    limits = settings.limits
    if np.any(limits.min_pa < ack.min_pressure_pa) or np.any(limits.max_pa > ack.max_pressure_pa):
        return (
            f"configured limits {limits.min_pa.min():.0f}..{limits.max_pa.max():.0f} Pa exceed the "
            f"controller's {ack.min_pressure_pa}..{ack.max_pressure_pa} Pa"
        )
    watchdog_s = ack.watchdog_timeout_ms * 1e-3
    if settings.heartbeat_period_s > watchdog_s / 2:
        return (
            f"heartbeat_period_s {settings.heartbeat_period_s} s is more than half the controller's "
            f"watchdog timeout ({watchdog_s} s): one late heartbeat would vent the hand"
        )
    return ""
