"""The driver's runner and core against the simulated firmware, in simulated time.

:class:`VirtualLink` stands where the serial port stands: the firmware ticks only as the runner's
reads and rests advance the simulated clock, bytes travel instantly, and the simulator's faults
apply as on the pty (byte faults, output stalls, the device disappearing). Ticks are computed
``ticks_per_wake`` at a time, and host messages take effect at the next computed batch, as with the
real-time pty server. Nothing waits for real time, so every run is exactly repeatable.
"""

from __future__ import annotations

import dataclasses
import threading
from collections import deque
from collections.abc import Callable

import numpy as np

from osor_actuator.hysteresis import PlayHysteresis
from osor_actuator.sweep import ActuatorSweep
from osor_driver.core import DriverCore, DriverSettings, HandSample, LinkState, StepResult
from osor_driver.link import LinkError
from osor_driver.runner import DriverRunner
from osor_estimator import JointFrames
from osor_gestures.motion import GestureMove
from osor_kinematics import HandKinematics
from osor_sim.faults import FaultSettings
from osor_sim.firmware import ControllerFirmware, build_firmware
from osor_sim.output import ControllerOutput
from osor_sim.settings import SimSettings

#: Bytes a host's serial line buffers before the controller's own output queue fills (then whole
#: frames are dropped, osor_sim.output).
LINE_BUFFER_BYTES = 16_384


class VirtualLink:
    """The simulated controller behind an in-process serial line; its clock is the simulated time."""

    url = "virtual:osor-hand"
    low_latency = False

    def __init__(self, firmware: ControllerFirmware) -> None:
        self.firmware = firmware
        self.now_s = 0.0
        self.is_open = False
        self.bytes_written = 0
        self._period_s = 1.0 / firmware.settings.telemetry_rate_hz
        self._batch = firmware.settings.ticks_per_wake
        self._next_tick_s = self._period_s
        self._scheduled: deque[tuple[float, bytes]] = deque()  # computed ahead, not sent yet
        self._output = ControllerOutput(firmware)
        self._inbox = bytearray()  # arrived at the host, not read yet
        self.tick_times_s: list[np.ndarray] = []  # every tick's device time, batch by batch ...
        self.true_angles_rad: list[np.ndarray] = []  # ... and the plant's joint angles at its end
        faults = firmware.faults
        self._loss_at_s = faults.port_loss_at_s
        self._gone_until_s: float | None = None

    @property
    def gone(self) -> bool:
        return self._gone_until_s is not None and self.now_s < self._gone_until_s

    def open(self) -> None:
        if self.gone:
            raise LinkError(f"cannot open {self.url!r}: no such device")
        self.is_open = True
        self._inbox.clear()

    def close(self) -> None:
        self.is_open = False

    def read(self, timeout_s: float) -> bytes:
        self._check()
        deadline_s = self.now_s + timeout_s
        while not self._inbox and self.now_s < deadline_s:
            self._advance(min(self._next_event_s(), deadline_s))
            self._check()
        data = bytes(self._inbox)
        self._inbox.clear()
        return data

    def write(self, data: bytes) -> None:
        self._check()
        self.bytes_written += len(data)
        self._output.queue(self.firmware.receive(data, self.now_s), self.now_s, tick=False)
        self._deliver()

    def rest(self, seconds: float) -> None:
        self._advance(self.now_s + seconds)

    def fall_behind(self, seconds: float) -> None:
        """The emulator starved of CPU, handled as the pty server handles it: the next ``seconds``
        of control periods run unsent, and the stream resumes after them."""
        start_s = self._next_tick_s
        self.firmware.run_unsent(start_s, start_s + seconds)
        self._next_tick_s = start_s + seconds

    def _check(self) -> None:
        if self.gone or not self.is_open:
            raise LinkError(f"{self.url!r}: the device disappeared")

    def _next_event_s(self) -> float:
        return self._scheduled[0][0] if self._scheduled else self._next_tick_s

    def _advance(self, until_s: float) -> None:
        """Run the controller up to ``until_s``, delivering each tick's frames at its own time."""
        while self._next_event_s() <= until_s:
            if not self._scheduled:
                times = self._next_tick_s + self._period_s * np.arange(self._batch)
                self._next_tick_s = float(times[-1]) + self._period_s
                frames = self.firmware.ticks(times, np.full(self._batch, self._period_s))
                self._scheduled.extend(zip(times.tolist(), frames, strict=True))
                self.tick_times_s.append(times)
                self.true_angles_rad.append(self.firmware.period_angles_rad)
            tick_s, frames = self._scheduled.popleft()
            self.now_s = max(self.now_s, tick_s)
            self._lose_port_if_due()
            self._output.queue(frames, tick_s)
            self._deliver()
        self.now_s = max(self.now_s, until_s)
        self._deliver()

    def _lose_port_if_due(self) -> None:
        if self._loss_at_s is not None and self.now_s >= self._loss_at_s:
            self._gone_until_s = self._loss_at_s + self.firmware.faults.port_loss_s
            self._loss_at_s = None
            self.is_open = False
        if self.gone:
            self._output.clear()

    def _deliver(self) -> None:
        output = self._output
        if self.is_open and not self.gone and output.releasable(self.now_s):
            room = LINE_BUFFER_BYTES - len(self._inbox)
            self._inbox += output.pending[:room]
            del output.pending[:room]


class SimulatedClock:
    """The runner's clock: the virtual link's; resting advances it. ``offset_s`` shifts the host's
    monotonic clock against the controller's (a controller clock that stepped back, seen from the
    host)."""

    def __init__(self, link: VirtualLink) -> None:
        self.link = link
        self.offset_s = 0.0

    def monotonic_s(self) -> float:
        return self.link.now_s + self.offset_s

    def stamp_ns(self) -> int:
        return round(self.link.now_s * 1e9)

    def rest(self, wake: threading.Event, seconds: float) -> bool:
        if wake.is_set():
            wake.clear()
            return True
        self.link.rest(seconds)
        return False


class Log:
    """A logger that keeps (level, message)."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def _keep(self, level: str) -> Callable[[str], None]:
        return lambda message: self.lines.append((level, message))

    def __getattr__(self, level: str) -> Callable[[str], None]:
        if level in ("debug", "info", "warning", "error"):
            return self._keep(level)
        raise AttributeError(level)

    def messages(self, level: str | None = None) -> list[str]:
        return [message for kind, message in self.lines if level is None or kind == level]


class SimulatedHand:
    """A runner, its core and the simulated firmware, connected; everything in simulated time."""

    def __init__(
        self,
        sim_settings: SimSettings,
        kinematics: HandKinematics,
        settings: DriverSettings | None = None,
        *,
        frames: JointFrames | None = None,
        output_every: int = 1,
        connect: bool = True,
        **faults: object,
    ) -> None:
        if faults:
            sim_settings = dataclasses.replace(sim_settings, faults=FaultSettings(**faults))
        self.firmware = build_firmware(sim_settings)
        self.link = VirtualLink(self.firmware)
        frames = JointFrames.from_kinematics(kinematics) if frames is None else frames
        # By default the driver is told what the simulated hand has fitted, as ``osor up --scene`` tells it.
        settings = DriverSettings(absent_imus=sim_settings.imu.absent_imus) if settings is None else settings
        self.core = DriverCore(frames, kinematics, settings)
        self.core.set_output_every(output_every)
        self.log = Log()
        self.samples: list[HandSample] = []
        self.setpoints: list[np.ndarray] = []
        self.refusals: list[str] = []
        self.clock = SimulatedClock(self.link)
        self.runner = DriverRunner(self.core, self.link, self._publish, self.log, self.clock)
        if connect:
            self.runner.connect()

    @property
    def now_s(self) -> float:
        return self.link.now_s

    @property
    def plant(self):
        return self.firmware.plant

    def _publish(self, result: StepResult) -> None:
        self.samples += result.samples
        if result.setpoints_pa is not None:
            self.setpoints.append(result.setpoints_pa.copy())
        if result.refusal is not None:
            self.refusals.append(result.refusal)

    def run(self, seconds: float, until: Callable[[SimulatedHand], bool] | None = None) -> bool:
        """Serve for ``seconds`` of simulated time, or until ``until(self)`` holds (looked at once a
        sample has been published); returns whether it held."""
        deadline_s = self.now_s + seconds
        while self.now_s < deadline_s:
            if until is not None and self.samples and until(self):
                return True
            if self.core.state is LinkState.CLOSED:
                self.link.rest(deadline_s - self.now_s)
                break
            self.runner.serve()
        return bool(self.samples) and until(self) if until is not None else True

    def command(self, pressure_pa: np.ndarray | float):
        return self.runner.command(np.broadcast_to(np.asarray(pressure_pa, float), (12,)).copy())

    def close(self) -> bool:
        """The runner's close, in simulated time: vent, wait for the chambers to empty, close."""
        return self.runner.close()

    def true_angles_rad(self, device_time_s: np.ndarray) -> np.ndarray:
        """The plant's joint angles (n, 12) at the end of the ticks at ``device_time_s`` (n,):
        samples' own times, not the later moments they were published at."""
        times = np.concatenate(self.link.tick_times_s)
        return np.concatenate(self.link.true_angles_rad)[np.searchsorted(times, device_time_s - 1e-9)]

    def last_error_angle_deg(self, joints: list[int] | None = None) -> float:
        """Worst |estimate - truth| over ``joints`` (default all) in the last sample, degrees."""
        sample = self.samples[-1]
        joints = list(range(12)) if joints is None else joints
        return float(np.rad2deg(np.abs(sample.angle_rad[joints] - self.plant.angle_rad[joints]).max()))


def run_sweep(hand: SimulatedHand, sweep: ActuatorSweep, period_s: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Command ``sweep`` as ``osor calibrate --actuators`` does (one command per period) and keep the
    last measured pressures and joint angles of each period, (n, 12) each."""
    start_s, pressure, angle = hand.now_s, [], []
    while hand.now_s - start_s < sweep.duration_s:
        hand.command(sweep.pressures(hand.now_s - start_s))
        hand.run(period_s)
        sample = hand.samples[-1]  # the newest: a hand at rest streams at the idle rate, not every period
        pressure.append(sample.pressure_pa)
        angle.append(sample.angle_rad)
        del hand.samples[:-1]
    hand.command(0.0)
    return np.array(pressure), np.array(angle)


def follow_move(
    hand: SimulatedHand, move: GestureMove, hysteresis: PlayHysteresis, period_s: float = 0.02
) -> np.ndarray:
    """One period of the gesture node: serve ``period_s``, then hand the newest sample to the
    hysteresis compensation and to ``move``, as the node does with each message, and command what
    the move answers (returned). Only that newest sample is kept."""
    hand.run(period_s)
    sample = hand.samples[-1]
    hysteresis.update(sample.pressure_pa)
    command = move.step(hand.now_s, sample.angle_rad, sample.velocity_rad_s, sample.pressure_pa)
    hand.command(command)
    del hand.samples[:-1]
    return command
