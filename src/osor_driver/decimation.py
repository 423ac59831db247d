"""Which handed-over samples each topic publishes, by the controller's clock.

At the full telemetry rate the core hands over every ``output_every``-th frame and each topic takes
every n-th of those; while the hand is at rest the controller streams at its idle rate and every
frame is handed over. Counting frames would then publish a 200-Hz topic at a fifth of the idle
rate, so each topic takes a sample once its period has passed on the device clock, less half a
frame period for the clock's jitter.
"""

from __future__ import annotations

import math


class RateGate:
    """Passes at most one sample per period of ``rate_hz`` (0: none) on the device clock."""

    def __init__(self, rate_hz: float, frame_period_s: float) -> None:
        self.enabled = rate_hz > 0
        self._period_s = (1.0 / rate_hz if self.enabled else math.inf) - frame_period_s / 2
        self._last_s = -math.inf

    def passes(self, device_time_s: float) -> bool:
        """Whether the sample taken at ``device_time_s`` is published; a clock that went back (a new
        session) starts over."""
        if not self.enabled:
            return False
        if self._last_s <= device_time_s < self._last_s + self._period_s:
            return False
        self._last_s = device_time_s
        return True
