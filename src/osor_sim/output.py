"""The controller's serial output: byte faults, stalls and overflow, shared by the real-time pty
server and the simulated-time virtual link.

A controller whose host stops reading drops whole frames once its buffer is full (counted in
STATUS ``tx_frames_dropped``), never partial ones, as a real UART's driver would. An injected
stall holds the output back, then releases what has queued.
"""

from __future__ import annotations

import numpy as np

from .faults import ByteFaults
from .firmware import ControllerFirmware

#: Bytes of output buffered for a host that is not reading before whole frames are dropped.
MAX_PENDING_TX_BYTES = 16_384


class ControllerOutput:
    """Bytes the controller has sent and the host has not taken yet."""

    def __init__(self, firmware: ControllerFirmware) -> None:
        self.firmware = firmware
        self.faults = firmware.faults
        self.byte_faults = ByteFaults(self.faults, np.random.default_rng([firmware.settings.seed, 3]))
        self.pending = bytearray()
        self._stalled_until_s = 0.0

    def queue(self, frames: bytes, now_s: float, *, tick: bool = True) -> None:
        """Frames the controller sent at ``now_s``: a control period's (``tick``), with which an
        injected stall may begin, or replies to the host."""
        spike = self.faults.latency_spike_probability
        if tick and spike and self.byte_faults.rng.random() < spike:
            self._stalled_until_s = now_s + self.faults.latency_spike_s
        if not frames:
            return
        if len(self.pending) + len(frames) > MAX_PENDING_TX_BYTES:
            self.firmware.tx_frames_dropped += frames.count(b"\x00")
        else:
            self.pending += self.byte_faults.apply(frames)

    def releasable(self, now_s: float) -> bool:
        """Whether queued bytes may go out now (not during a stall)."""
        return bool(self.pending) and now_s >= self._stalled_until_s

    def clear(self) -> None:
        self.pending.clear()
