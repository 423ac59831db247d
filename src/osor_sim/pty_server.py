"""Runs the emulated controller in real time behind a pseudo-terminal.

The host opens the pty's slave path exactly like a USB serial device. The server keeps the slave
open itself so a host that disconnects and reconnects finds the same device, puts it in raw mode
(no echo, no newline translation) and never blocks on output: when the host stops reading, frames
are dropped whole and counted, as a real controller's UART would overrun.
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import threading
import time
import tty
from pathlib import Path

from .firmware import ControllerFirmware

#: Bytes of output the server buffers for a host that is not reading before it drops frames.
MAX_PENDING_TX_BYTES = 16_384
#: If the loop falls this far behind real time it resynchronises instead of bursting to catch up.
MAX_LAG_S = 0.05


class PtyServer:
    """A pseudo-terminal with the emulated controller on its master side."""

    def __init__(self, firmware: ControllerFirmware, link_path: Path | None = None) -> None:
        self.firmware = firmware
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.device_path = os.ttyname(self._slave)
        self.link_path = link_path
        if link_path is not None:
            link_path.unlink(missing_ok=True)
            link_path.symlink_to(self.device_path)
        self.overruns = 0
        self._pending = bytearray()

    def run(self, stop: threading.Event) -> None:
        """Serve until ``stop`` is set, one firmware tick per telemetry period."""
        period_s = 1.0 / self.firmware.settings.telemetry_rate_hz
        sim_time_s = 0.0
        deadline = time.monotonic()
        while not stop.is_set():
            self._send(self.firmware.receive(self._read_available(), sim_time_s))
            sim_time_s += period_s
            self._send(self.firmware.tick(sim_time_s, period_s))
            deadline += period_s
            delay = deadline - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -MAX_LAG_S:
                self.overruns += 1
                deadline = time.monotonic()

    def _read_available(self) -> bytes:
        chunks = []
        while select.select([self._master], [], [], 0)[0]:
            try:
                chunk = os.read(self._master, 65536)
            except OSError as error:  # EIO when no slave is open on some kernels
                if error.errno in (errno.EIO, errno.EAGAIN):
                    break
                raise
            if not chunk:
                break
            chunks.append(chunk)
        return b"".join(chunks)

    def _send(self, data: bytes) -> None:
        if data:
            if len(self._pending) + len(data) > MAX_PENDING_TX_BYTES:
                self.firmware.tx_frames_dropped += data.count(b"\x00")
            else:
                self._pending += data
        if not self._pending:
            return
        try:
            written = os.write(self._master, self._pending)
        except BlockingIOError:
            return
        del self._pending[:written]

    def close(self) -> None:
        """Close both ends and remove the symlink."""
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        if self.link_path is not None and self.link_path.is_symlink():
            self.link_path.unlink()
