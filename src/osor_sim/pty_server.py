"""Runs the emulated controller in real time behind a pseudo-terminal.

The host opens the pty's slave path exactly like a USB serial device. The server keeps the slave
open itself so a host that disconnects and reconnects finds the same device, puts it in raw mode
(no echo, no newline translation) and never blocks on output: when the host stops reading, frames
are dropped whole and counted, as a real controller's UART would overrun.

Link faults (osor_sim.faults) are applied here: bytes dropped or corrupted on the way out, output
stalls, and the device vanishing for a while (with ``link_path``, it comes back at the same path).

With ``report``, each time the hand comes to rest (the controller goes idle) the scene's objects
are checked and what changed is reported (``osor_sim.grasp_report``): at rest, so the check never
takes time from a moving hand's ticks.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import select
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .firmware import ControllerFirmware
from .grasp_report import GraspReport
from .output import ControllerOutput

#: If the loop falls this far behind real time it runs the missed periods without sending their
#: frames, instead of bursting them out late.
MAX_LAG_S = 0.05
#: While the controller streams at its idle rate the server sleeps until host bytes arrive, the next
#: idle frame or the watchdog is due, or this long at most: a valve that a noisy reading opens
#: meanwhile (regulation ripple) streams the full rate again no later than this.
IDLE_POLL_S = 0.04


class PtyServer:
    """A pseudo-terminal with the emulated controller on its master side."""

    def __init__(
        self, firmware: ControllerFirmware, link_path: Path | None = None, report: Callable[[str], None] | None = None
    ) -> None:
        self.firmware = firmware
        self.link_path = link_path
        contact = firmware.plant.contact
        self._objects_report = (GraspReport(contact.objects), report) if report and contact is not None else None
        self._was_idle = False
        self.overruns = 0
        self.port_losses = 0
        self._faults = firmware.faults
        self._output = ControllerOutput(firmware)
        self._open_pty()

    def _open_pty(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.device_path = os.ttyname(self._slave)
        if self.link_path is not None:
            temporary = self.link_path.with_name(self.link_path.name + ".new")
            temporary.unlink(missing_ok=True)
            temporary.symlink_to(self.device_path)
            temporary.replace(self.link_path)  # atomic: the path always names a device or nothing

    def _close_pty(self) -> None:
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._output.clear()

    def run(self, stop: threading.Event) -> None:
        """Serve until ``stop`` is set: ``ticks_per_wake`` firmware ticks computed at once
        (``ControllerFirmware.ticks``), each tick's frames written at the start of its own
        telemetry period.

        Computing several ticks per wake-up keeps numpy's working set warm (a tick costs about
        twice as much after a 1-ms sleep) and samples the IMUs of all of them in one batch; host
        messages are read once per wake-up, so they take effect up to ``ticks_per_wake`` periods
        later, like a controller that polls its UART. While the controller streams at its idle
        rate, the server rests instead (``_rest_idle``)."""
        period_s = 1.0 / self.firmware.settings.telemetry_rate_hz
        ticks_per_wake = self.firmware.settings.ticks_per_wake
        sim_time_s = 0.0
        deadline = time.monotonic()
        loss_at = self._faults.port_loss_at_s
        dt_s = np.full(ticks_per_wake, period_s)
        while not stop.is_set():
            if loss_at is not None and self.port_losses == 0 and sim_time_s >= loss_at:
                self._lose_port(stop)
                deadline = time.monotonic()
            self._send(self.firmware.receive(self._read_available(), sim_time_s), sim_time_s, tick=False)
            if self.firmware.idle:
                if not self._was_idle and self._objects_report is not None:
                    self._report_objects(*self._objects_report, sim_time_s)
                self._was_idle = True
                sim_time_s, deadline = self._rest_idle(sim_time_s, deadline, period_s, loss_at)
                continue
            self._was_idle = False
            times_s = sim_time_s + period_s * np.arange(1, ticks_per_wake + 1)
            sim_time_s = float(times_s[-1])
            ticks = zip(times_s.tolist(), self.firmware.ticks(times_s, dt_s), strict=True)
            for index, (tick_time_s, frames) in enumerate(ticks):
                if index and frames:  # the first tick's frames go out now, as with one tick per wake-up
                    delay = deadline - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                self._send(frames, tick_time_s)
                deadline += period_s
            delay = deadline - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -MAX_LAG_S:
                # Starved of CPU: the periods missed still run (watchdog, regulation, physics), as
                # a real controller's would, but their frames are never sent. One long step with
                # the valves as they were would carry a filling chamber far past its setpoint.
                # The device clock keeps wall time: what the catch-up itself costs is caught up
                # on the next pass.
                self.overruns += 1
                deadline = time.monotonic()
                self._send(self.firmware.receive(self._read_available(), sim_time_s), sim_time_s, tick=False)
                self.firmware.run_unsent(sim_time_s, sim_time_s - delay)
                sim_time_s -= delay

    def _report_objects(self, grasps: GraspReport, report: Callable[[str], None], sim_time_s: float) -> None:
        """What changed about the scene's objects, now that the hand has come to rest; then what
        the host sent meanwhile, so that it counts before the periods that came due run."""
        for line in grasps.lines(self.firmware.plant.contacts()):
            report(line)
        self._send(self.firmware.receive(self._read_available(), sim_time_s), sim_time_s, tick=False)

    def _rest_idle(
        self, sim_time_s: float, deadline: float, period_s: float, loss_at: float | None
    ) -> tuple[float, float]:
        """A hand at rest: wait for the host, the controller's next event or IDLE_POLL_S, then run
        the periods that came due meanwhile at once (their frames, if any, go out now). Returns the
        new simulated time and deadline."""
        next_s = min(self.firmware.next_event_s, math.inf if loss_at is None else loss_at)
        wake = min(deadline + (next_s - sim_time_s - period_s), time.monotonic() + IDLE_POLL_S)
        with contextlib.suppress(OSError):  # the slave closed: the next read says so
            select.select([self._master], [], [], max(0.0, wake - time.monotonic()))
        due = math.floor((time.monotonic() - deadline) / period_s) + 1
        if due <= 0:
            return sim_time_s, deadline
        times_s = sim_time_s + period_s * np.arange(1, due + 1)
        for tick_time_s, frames in zip(
            times_s.tolist(), self.firmware.ticks(times_s, np.full(due, period_s)), strict=True
        ):
            self._send(frames, tick_time_s)
        return float(times_s[-1]), deadline + due * period_s

    def _lose_port(self, stop: threading.Event) -> None:
        """The device vanishes (unplugged) for port_loss_s, then comes back as a new device."""
        self.port_losses += 1
        self._close_pty()
        if self.link_path is not None:
            self.link_path.unlink(missing_ok=True)
        stop.wait(self._faults.port_loss_s)
        self._open_pty()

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

    def _send(self, data: bytes, now_s: float, *, tick: bool = True) -> None:
        output = self._output
        output.queue(data, now_s, tick=tick)
        if not output.releasable(now_s):
            return
        try:
            written = os.write(self._master, output.pending)
        except BlockingIOError:
            return
        del output.pending[:written]

    def close(self) -> None:
        """Close both ends and remove the symlink."""
        self._close_pty()
        if self.link_path is not None and self.link_path.is_symlink():
            self.link_path.unlink()
