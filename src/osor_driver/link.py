"""The serial port to the valve controller: open, read what is waiting, write, close.

``serial.serial_for_url`` makes a pty path (the simulated hand), ``loop://`` and ``/dev/ttyUSB0``
one code path; the link cannot tell which it talks to, and knows nothing of the protocol (that is
the core's). Every error of the port, whatever raised it (pyserial, the OS), comes out as a
:class:`LinkError` naming the port, so a caller handles exactly one type as "the link failed".

Where the port has a file descriptor, reads and writes go straight to it, as pyserial itself does,
without its per-call overhead, which at 1 kHz telemetry is a large part of the read thread's work.
"""

from __future__ import annotations

import contextlib
import io
import os
import select
import time

import serial

WRITE_TIMEOUT_S = 1.0


class LinkError(RuntimeError):
    """The port cannot be opened, read or written, or the controller on it is unusable."""


class SerialLink:
    """One serial port, by pyserial URL; reopened at the same URL after every failure."""

    def __init__(self, url: str, baudrate: int = 2_000_000, write_timeout_s: float = WRITE_TIMEOUT_S) -> None:
        self.url = url
        self.baudrate = baudrate
        self.write_timeout_s = write_timeout_s
        self.low_latency = False  # whether the open port accepted low-latency mode
        self._port: serial.SerialBase | None = None
        self._fd: int | None = None  # the port's file descriptor, where it has one (pty, tty)

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def open(self) -> None:
        """Open the port and discard stale input."""
        try:
            self._port = serial.serial_for_url(
                self.url, baudrate=self.baudrate, timeout=0, write_timeout=self.write_timeout_s
            )
            self._port.reset_input_buffer()
        except (serial.SerialException, ValueError, OSError) as error:
            self.close()
            raise LinkError(f"cannot open {self.url!r}: {error}") from None
        self.low_latency = self._request_low_latency()
        try:
            self._fd = self._port.fileno()
            os.set_blocking(self._fd, False)  # pyserial opens it so; reads and writes rely on it
        except (AttributeError, io.UnsupportedOperation):  # loop:// and other URL handlers
            self._fd = None

    def _request_low_latency(self) -> bool:
        """Ask the serial driver for low-latency mode (ASYNC_LOW_LATENCY, as ``setserial low_latency``
        does); returns whether the port accepted it. An FTDI adapter then forwards what it received
        after 1 ms instead of its default 16-ms latency timer. A pty or ``loop://`` has no such
        setting, and the link works the same without it."""
        request = getattr(self._port, "set_low_latency_mode", None)
        if request is None:
            return False
        try:
            request(True)
        except (ValueError, NotImplementedError, OSError):  # ENOTTY on a pty; no TIOCSSERIAL support
            return False
        return True

    def read(self, timeout_s: float) -> bytes:
        """Every byte waiting, waiting up to ``timeout_s`` for the first: one pass per burst of
        frames. Asking for a fixed count would wait for the timeout, byte by byte would cost a pass
        per byte."""
        port = self._require_port()
        try:
            if self._fd is None:
                deadline = time.monotonic() + timeout_s
                while not (waiting := port.in_waiting) and time.monotonic() < deadline:
                    time.sleep(0.001)
                return port.read(waiting) if waiting else b""
            if not select.select([self._fd], [], [], timeout_s)[0]:
                return b""
            try:
                data = os.read(self._fd, 65536)
            except BlockingIOError:  # a spurious wake-up (the port is non-blocking)
                return b""
        except (serial.SerialException, OSError) as error:
            raise LinkError(f"reading {self.url!r} failed: {error}") from None
        if not data:  # readable but empty: the other end is gone (pyserial reports the same)
            raise LinkError(f"{self.url!r} reports data but returned none (device disconnected?)")
        return data

    def write(self, data: bytes) -> None:
        """Every byte of ``data``; raises LinkError if the controller has not taken it within the
        write timeout (it stopped reading) or the port failed."""
        port = self._require_port()
        try:
            if self._fd is None:
                port.write(data)
            else:
                self._write_all(data)
        except (serial.SerialException, OSError) as error:
            raise LinkError(f"writing {self.url!r} failed: {error}") from None

    def _write_all(self, data: bytes) -> None:
        """pyserial's write selects for writability after every write, a complete one too: a
        second system call per frame. Here a select happens only when the output buffer is full."""
        assert self._fd is not None
        unsent = memoryview(data)
        deadline_s = None
        while True:
            with contextlib.suppress(BlockingIOError):
                unsent = unsent[os.write(self._fd, unsent) :]
            if not unsent:
                return
            now_s = time.monotonic()
            deadline_s = now_s + self.write_timeout_s if deadline_s is None else deadline_s
            if now_s >= deadline_s or not select.select([], [self._fd], [], deadline_s - now_s)[1]:
                raise LinkError(
                    f"{self.url!r} took no output for {self.write_timeout_s} s ({len(unsent)} bytes unsent): "
                    "the controller stopped reading"
                )

    def close(self) -> None:
        port, self._port, self._fd = self._port, None, None
        if port is not None:
            with contextlib.suppress(serial.SerialException, OSError):
                port.close()

    def _require_port(self) -> serial.SerialBase:
        if self._port is None:
            raise LinkError(f"link to {self.url!r} is not open")
        return self._port
