"""The read thread around a :class:`DriverCore`: read the port, step the core, write what it
returns, publish its samples, rest until it needs the port again.

One lock serialises every call into the core, from the read thread and from the threads that
command (ROS callbacks), so the bytes the core returns are written in the order it encoded them.
A command's first setpoint step goes out from the commanding thread at once, and wakes the read
thread from its rest to stream the rest of the slew.

Errors: a :class:`LinkError` (the port failed) is the link lost, which the core handles (vent,
stale outputs, reconnect). Anything else is a bug: it is logged with its traceback, the hand is
vented as far as the port still allows, the read thread stops, and :attr:`DriverRunner.failed`
holds the exception, which stops the driver's process with a non-zero exit.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable
from typing import Protocol

import numpy as np

from osor_protocol.messages import HelloAck

from .commands import ValidatedCommand
from .core import DriverCore, DriverSettings, Level, LinkState, StepResult
from .link import LinkError, SerialLink
from .realtime import raise_above_process

READ_TIMEOUT_S = 0.02  # a quiet port is stepped this often (freshness, heartbeats)
JOIN_MARGIN_S = 2.0  # beyond the vent timeout, how long close() waits for the read thread


class Clock(Protocol):
    """Where the runner takes its time from, and how it rests."""

    def monotonic_s(self) -> float: ...
    def stamp_ns(self) -> int: ...
    def rest(self, wake: threading.Event, seconds: float) -> bool:
        """Wait up to ``seconds``; True if ``wake`` was set meanwhile."""
        ...


class SystemClock:
    """The real clocks: ``time.monotonic`` and, for message stamps, ``stamp_ns`` (the node's clock)."""

    def __init__(self, stamp_ns: Callable[[], int] = time.time_ns) -> None:
        self.stamp_ns = stamp_ns

    def monotonic_s(self) -> float:
        return time.monotonic()

    def rest(self, wake: threading.Event, seconds: float) -> bool:
        woken = wake.wait(seconds)
        wake.clear()
        return woken


class Logger(Protocol):
    """What the runner logs with: rclpy's node logger or a ``logging.Logger``."""

    def debug(self, message: str) -> object: ...
    def info(self, message: str) -> object: ...
    def warning(self, message: str) -> object: ...
    def error(self, message: str) -> object: ...


class DriverRunner:
    """Runs ``core`` on ``link``; ``publish`` gets every step's result (samples, setpoints, refusal)."""

    def __init__(
        self,
        core: DriverCore,
        link: SerialLink,
        publish: Callable[[StepResult], None],
        logger: Logger,
        clock: Clock | None = None,
    ) -> None:
        self.core = core
        self.link = link
        self.failed: BaseException | None = None
        self._publish = publish
        self._logger = logger
        clock = SystemClock() if clock is None else clock
        self._clock = clock
        self._monotonic_s = clock.monotonic_s
        self._stamp_ns = clock.stamp_ns
        self._lock = threading.Lock()
        self._wake = threading.Event()  # ends the read thread's rest: a command, a close
        self._thread: threading.Thread | None = None

    @property
    def lock(self) -> threading.Lock:
        """Hold it to read the core's state consistently (diagnostics)."""
        return self._lock

    # ---- lifecycle ------------------------------------------------------------------------------------

    def connect(self) -> HelloAck:
        """Open the port and handshake, in the calling thread; raises LinkError if the controller
        cannot be reached or is refused (the reason names the port)."""
        self.link.open()
        with self._lock:
            self._apply(self.core.port_opened(self._monotonic_s()))
        while self.core.state is LinkState.HANDSHAKING:
            self.serve()
        if self.core.state is not LinkState.CONNECTED:
            self.link.close()
            raise LinkError(f"{self.link.url}: {self.core.last_error}")
        assert self.core.hello is not None
        return self.core.hello

    def start(self) -> None:
        """Start the read thread: samples are published from now on."""
        self._thread = threading.Thread(target=self.run, name="osor-driver-reader", daemon=True)
        self._thread.start()

    def close(self) -> bool:
        """Vent, wait until the chambers read ~0 Pa (or the vent timeout), close the port. Returns
        whether venting was confirmed."""
        with self._lock:
            self._apply(self.core.close(self._monotonic_s()))
        self._wake.set()
        if self._thread is not None and self._thread.is_alive():
            self._thread.join(self.core.settings.vent_timeout_s + JOIN_MARGIN_S)
        else:
            while self.core.state is not LinkState.CLOSED and self.link.is_open:
                self.serve()
        self.link.close()
        return self.core.vented

    # ---- commands (any thread) --------------------------------------------------------------------------

    def command(self, pressure_pa: np.ndarray) -> ValidatedCommand:
        """Validate, clamp and start slewing to 12 targets; raises CommandError if refused."""
        with self._lock:
            command, result = self.core.command(pressure_pa, self._monotonic_s())
            self._apply(result)
        self._wake.set()
        return command

    def estop(self) -> None:
        with self._lock:
            self._apply(self.core.estop(self._monotonic_s()))

    def enable(self, on: bool) -> None:
        with self._lock:
            self._apply(self.core.enable(on, self._monotonic_s()))

    def reconfigure(self, settings: DriverSettings) -> None:
        with self._lock:
            self.core.reconfigure(settings)
        self._wake.set()

    def set_output_every(self, every: int) -> None:
        with self._lock:
            self.core.set_output_every(every)

    # ---- the read thread --------------------------------------------------------------------------------

    def run(self) -> None:
        """The read thread: serve until the link is closed, or until a bug stops it (``failed``)."""
        raise_above_process()
        try:
            while self.core.state is not LinkState.CLOSED:
                self.serve()
        except Exception as error:  # a bug, not a link failure: stop, loudly, with the hand vented
            self.failed = error
            self._logger.error(f"driver stopped by an internal error; venting:\n{traceback.format_exc()}")
            self._vent_after_bug()

    def serve(self) -> None:
        """One pass of the read thread (a test in simulated time calls it directly): reconnect if the
        link is lost; else read what is waiting, step, write, publish, then rest if the core allows."""
        if self.core.state is LinkState.LOST:
            self._reconnect()
            return
        try:
            data = self.link.read(READ_TIMEOUT_S)
        except LinkError as error:
            with self._lock:
                self._apply(self.core.link_failed(str(error), self._monotonic_s()))
            return
        now_s, stamp_ns = self._monotonic_s(), self._stamp_ns()
        with self._lock:
            result = self.core.step(data, now_s, stamp_ns)
            self._apply(result)
            self.core.finish()
        rest_s = result.rest_until_s - self._monotonic_s()
        if rest_s > 0:
            self._clock.rest(self._wake, rest_s)

    def _reconnect(self) -> None:
        wait_s = self.core.reconnect_at_s - self._monotonic_s()
        if wait_s > 0 and self._clock.rest(self._wake, wait_s):
            return  # woken early (a close): look at the state again
        try:
            self.link.open()
        except LinkError as error:
            with self._lock:
                self._apply(self.core.port_open_failed(str(error), self._monotonic_s()))
            return
        with self._lock:
            self._apply(self.core.port_opened(self._monotonic_s()))

    def _apply(self, result: StepResult) -> None:
        """Write, publish, log and close as ``result`` asks (hold the lock)."""
        if result.to_write:
            try:
                self.link.write(bytes(result.to_write))
            except LinkError as error:
                if result.close_port:  # the port was being given up anyway (its last vent failed)
                    self._logger.warning(f"{error}; the controller's watchdog vents the hand")
                else:
                    self._apply(self.core.link_failed(str(error), self._monotonic_s()))
        for event in result.events:
            self._log(event.level, event.message)
        self._publish(result)
        if result.close_port:
            self.link.close()

    def _log(self, level: Level, message: str) -> None:
        if level >= Level.ERROR:
            self._logger.error(message)
        elif level >= Level.WARNING:
            self._logger.warning(message)
        elif level >= Level.INFO:
            self._logger.info(message)
        else:
            self._logger.debug(message)

    def _vent_after_bug(self) -> None:
        """Vent through the core if it still can, else leave it to the controller's watchdog."""
        try:
            with self._lock:
                result = self.core.estop(self._monotonic_s())
                if result.to_write:
                    self.link.write(bytes(result.to_write))
        except Exception:  # the core is in an unknown state; the controller's watchdog vents in 0.5 s
            self._logger.error("could not vent; the controller's watchdog vents the hand")
        finally:
            self.link.close()
