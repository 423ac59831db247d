"""Freshness of telemetry, as pure functions: the controller's wrapping clock, and late frames.

A frame's *delay* is its host read time minus its device time: the transport delay plus a clock
offset. Its running minimum, the *baseline*, is the freshest delay seen. A frame whose delay
exceeds the baseline by ``max_frame_lag_s`` was read long after it was sent (a backlog after a
stall): it is still fused, but it is not published as fresh.

The baseline may rise at ``BASELINE_RECOVERY`` seconds per second. A backlog drains far faster
than that, so its frames still count as late, while a device clock drifting by 100 ppm is absorbed
100 times over. The same baseline predicts when the next output frame can be read at the earliest
(device time + baseline), which times the read thread's rest: rising 50 µs per 5-ms output cycle,
it makes that prediction at most 50 µs late.

A device clock that steps back, or runs slow by more than that 1 %, would leave every frame late
for good: nothing published while the link looks healthy. A backlog is read in a burst, in far less
host time than it spans; frames still late after ``RESYNC_AFTER_S`` of host time are not a backlog,
and the baseline is reset to their delay.
"""

from __future__ import annotations

DEVICE_CLOCK_WRAP_US = 1 << 32
BASELINE_RECOVERY = 0.01
RESYNC_AFTER_S = 1.0  # host time frames may stay late before the baseline is taken to be wrong


def unwrap_steps(previous_us: int | None, device_time_us: list[int]) -> list[float]:
    """Seconds from each frame's predecessor to it (0 for a session's first frame, ``previous_us``
    None), from the controller's microsecond clock, which wraps at 2**32.

    Python integers: for the few frames of a batch they are several times cheaper than numpy."""
    previous = device_time_us[0] if previous_us is None else previous_us
    steps = []
    for time_us in device_time_us:
        steps.append(((time_us - previous) % DEVICE_CLOCK_WRAP_US) * 1e-6)
        previous = time_us
    return steps


def advance_baseline(baseline_s: float | None, read_s: float, device_s: float, dt_s: float) -> float:
    """The baseline after a frame read at ``read_s`` (host) with device time ``device_s``, ``dt_s``
    after its predecessor."""
    delay = read_s - device_s
    if baseline_s is None or delay < baseline_s:
        return delay
    return baseline_s + BASELINE_RECOVERY * dt_s


def is_late(baseline_s: float, read_s: float, device_s: float, max_frame_lag_s: float) -> bool:
    """Whether a frame was read more than ``max_frame_lag_s`` later than the freshest delay allows."""
    return read_s - device_s - baseline_s > max_frame_lag_s


def late_since(late_since_s: float | None, late: bool, read_s: float) -> float | None:
    """Host time since which every frame has been late (None: the last one was not)."""
    if not late:
        return None
    return read_s if late_since_s is None else late_since_s


def resync_due(late_since_s: float | None, read_s: float) -> bool:
    """Whether frames have stayed late too long for a backlog: the baseline is wrong."""
    return late_since_s is not None and read_s - late_since_s > RESYNC_AFTER_S
