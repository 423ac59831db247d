"""The driver loop: one thread reads telemetry, estimates joint angles and hands each sample on.

Measured on this machine (issue 5): a reader thread that decodes and publishes itself keeps the
telemetry -> publish latency lowest, so the thread calls ``sink`` directly; the ROS node's sink
only builds messages. The same thread sends heartbeats, so a stalled driver lets the controller's
watchdog vent the hand, which is the safe outcome.

Safety: the controller starts vented (HELLO), commands are validated and clamped before they are
sent, and :meth:`HandDriver.vent_and_close` vents and waits for the chambers to empty on every exit.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import serial

from osor_kinematics import HandKinematics
from osor_msgs_py.layout import NUM_CHAMBERS
from osor_protocol.messages import (
    ClearFaults,
    Heartbeat,
    HelloAck,
    Setpoints,
    Status,
    StatusFlag,
    Telemetry,
    TelemetryScale,
    Vent,
)

from .commands import PressureLimits, ValidatedCommand, validate_command
from .estimator import EstimatorSettings, JointAngleEstimator
from .link import ControllerLink, LinkError

ALL_CHANNELS = (1 << NUM_CHAMBERS) - 1
DEVICE_CLOCK_WRAP_US = 1 << 32
VENTED_BELOW_PA = 2_000.0  # twice the controller's regulation deadband
VENT_SETTLE_S = 0.1  # the chambers must stay vented this long before the port closes


class LinkState(StrEnum):
    CONNECTING = "connecting"
    CONNECTED = "connected"
    LOST = "lost"
    CLOSED = "closed"


@dataclass(frozen=True)
class HandSample:
    """Everything one telemetry frame tells, in SI units and contract order."""

    receive_time_ns: int  # host clock (the sink's clock) when the frame was decoded
    device_time_s: float  # controller clock, unwrapped
    pressure_pa: np.ndarray
    angle_rad: np.ndarray
    velocity_rad_s: np.ndarray
    accel_m_s2: np.ndarray
    gyro_rad_s: np.ndarray
    imu_valid: np.ndarray
    status: StatusFlag


@dataclass(frozen=True)
class DriverSettings:
    heartbeat_period_s: float = 0.1
    handshake_timeout_s: float = 2.0
    vent_timeout_s: float = 2.0
    limits: PressureLimits = field(default_factory=PressureLimits.uniform)
    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)


class HandDriver:
    """Owns the link, the estimator and the read thread."""

    def __init__(
        self,
        link: ControllerLink,
        kinematics: HandKinematics,
        *,
        sink: Callable[[HandSample], None],
        clock_ns: Callable[[], int],
        settings: DriverSettings = DriverSettings(),
        on_error: Callable[[str], None] = lambda message: None,
    ) -> None:
        self.link = link
        self.settings = settings
        self.estimator = JointAngleEstimator(kinematics, settings.estimator)
        self._sink = sink
        self._clock_ns = clock_ns
        self._on_error = on_error
        self.state = LinkState.CONNECTING
        self.hello: HelloAck | None = None
        self.last_status: Status | None = None
        self.last_sample: HandSample | None = None
        self.last_command: ValidatedCommand | None = None
        self.samples_received = 0
        self._scale: TelemetryScale | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._device_clock_us: int | None = None
        self._device_time_s = 0.0
        self._next_heartbeat = 0.0

    def connect(self) -> HelloAck:
        """Open the port and handshake; the controller vents on HELLO, so the hand starts safe."""
        self.hello = self.link.open(self.settings.handshake_timeout_s)
        self._scale = TelemetryScale.from_hello(self.hello)
        self._check_limits(self.hello)
        self.state = LinkState.CONNECTED
        return self.hello

    def start_reading(self) -> None:
        """Start the read thread: samples reach the sink from now on."""
        self._thread = threading.Thread(target=self._run, name="osor-driver-reader", daemon=True)
        self._thread.start()

    def _check_limits(self, ack: HelloAck) -> None:
        limits = self.settings.limits
        if np.any(limits.min_pa < ack.min_pressure_pa) or np.any(limits.max_pa > ack.max_pressure_pa):
            self.link.close()
            raise LinkError(
                f"configured limits {limits.min_pa.min():.0f}..{limits.max_pa.max():.0f} Pa exceed the "
                f"controller's {ack.min_pressure_pa}..{ack.max_pressure_pa} Pa"
            )

    def command(self, pressure_pa: np.ndarray) -> ValidatedCommand:
        """Validate, clamp and send 12 setpoints; raises CommandError with the reason if rejected."""
        command = validate_command(pressure_pa, self.settings.limits)
        if self.last_sample is not None and StatusFlag.WATCHDOG_VENTED in self.last_sample.status:
            # A fresh command after a watchdog vent means the host is back; release the latch.
            self._on_error("controller watchdog had vented the hand; clearing the fault for a new command")
            self.link.send(ClearFaults())
        self.link.send(Setpoints(command.pressure_pa))
        self.last_command = command
        return command

    def vent(self) -> None:
        """Command every chamber to 0 Pa gauge."""
        self.link.send(Vent(ALL_CHANNELS))
        self.last_command = validate_command(np.zeros(NUM_CHAMBERS), self.settings.limits)

    def is_vented(self) -> bool:
        sample = self.last_sample
        return sample is not None and bool(np.all(np.abs(sample.pressure_pa) < VENTED_BELOW_PA))

    def vent_and_close(self) -> bool:
        """Vent, wait until the chambers read near 0 Pa (or the timeout), stop and close. Returns vented."""
        vented = False
        if self.state is LinkState.CONNECTED:
            try:
                self.vent()
                vented = self._wait_until_vented()
            except (serial.SerialException, LinkError, OSError) as error:
                self._on_error(f"could not vent on close: {error}")
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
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

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                for message in self.link.read():
                    if isinstance(message, Telemetry):
                        self._on_telemetry(message)
                    elif isinstance(message, Status):
                        self.last_status = message
                now = time.monotonic()
                if now >= self._next_heartbeat:
                    self.link.send(Heartbeat())
                    self._next_heartbeat = now + self.settings.heartbeat_period_s
        except (serial.SerialException, LinkError, OSError) as error:
            if not self._stop.is_set():
                self.state = LinkState.LOST
                self._on_error(f"serial link lost: {error}; outputs are stale, the controller watchdog vents")

    def _unwrap_device_time(self, device_time_us: int) -> float:
        if self._device_clock_us is None:
            self._device_clock_us = device_time_us
            return 0.0
        step_us = (device_time_us - self._device_clock_us) % DEVICE_CLOCK_WRAP_US
        self._device_clock_us = device_time_us
        return step_us * 1e-6

    def _on_telemetry(self, telemetry: Telemetry) -> None:
        scale = self._scale
        assert scale is not None
        dt_s = self._unwrap_device_time(telemetry.device_time_us)
        self._device_time_s += dt_s
        accel = scale.accel_m_s2(telemetry.imu_raw)
        gyro = scale.gyro_rad_s(telemetry.imu_raw)
        self.estimator.update(accel, gyro, telemetry.imu_valid, dt_s)
        sample = HandSample(
            receive_time_ns=self._clock_ns(),
            device_time_s=self._device_time_s,
            pressure_pa=telemetry.pressure_pa,
            angle_rad=self.estimator.angle_rad,
            velocity_rad_s=self.estimator.velocity_rad_s,
            accel_m_s2=accel,
            gyro_rad_s=gyro,
            imu_valid=telemetry.imu_valid,
            status=telemetry.status,
        )
        self.last_sample = sample
        self.samples_received += 1
        self._sink(sample)
