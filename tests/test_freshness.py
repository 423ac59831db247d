"""The controller's wrapping clock and late frames, as pure functions."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from osor_driver.freshness import (
    DEVICE_CLOCK_WRAP_US,
    RESYNC_AFTER_S,
    advance_baseline,
    is_late,
    late_since,
    resync_due,
    unwrap_steps,
)


@given(st.integers(0, DEVICE_CLOCK_WRAP_US - 1), st.lists(st.integers(1, 10_000), min_size=1, max_size=50))
def test_unwrapping_recovers_every_step_across_the_wrap(start_us, steps_us):
    times, now = [], start_us
    for step in steps_us:
        now += step
        times.append(now % DEVICE_CLOCK_WRAP_US)
    assert unwrap_steps(start_us, times) == [step * 1e-6 for step in steps_us]


def test_a_sessions_first_frame_has_no_step():
    assert unwrap_steps(None, [5000, 6000]) == [0.0, 0.001]


def test_a_backlog_after_a_stall_is_late_and_a_drifting_clock_is_not():
    baseline, lateness = None, []
    # 1 kHz, read as sent (delay 2 ms); then a 0.3 s stall delivers 300 frames at once.
    for k in range(1000):
        baseline = advance_baseline(baseline, 0.002 + k * 1e-3, k * 1e-3, 1e-3)
    for k in range(1000, 1300):
        read_s = 1.3 + 0.002
        baseline = advance_baseline(baseline, read_s, k * 1e-3, 1e-3)
        lateness.append(is_late(baseline, read_s, k * 1e-3, 0.05))
    assert all(lateness[:240]) and not lateness[-1]
    # A device clock 100 ppm slow: delays grow by 0.1 ms per second, absorbed by the baseline.
    baseline = None
    for k in range(60_000):
        device_s = k * 1e-3 * (1 - 1e-4)
        baseline = advance_baseline(baseline, 0.002 + k * 1e-3, device_s, 1e-3)
        assert not is_late(baseline, 0.002 + k * 1e-3, device_s, 0.05)


def test_a_backlog_read_in_a_burst_stays_late_and_late_frames_for_longer_resync():
    """2 s of frames read within 0.2 s of host time (a backlog): never due. Frames late for more
    than RESYNC_AFTER_S of host time at the normal pace: due."""
    since = None
    for k in range(2000):  # the backlog's frames, read 0.1 ms apart
        since = late_since(since, True, 10.0 + k * 1e-4)
        assert not resync_due(since, 10.0 + k * 1e-4)
    assert late_since(since, False, 10.3) is None  # drained: fresh again
    since = None
    for k in range(1200):  # late at the normal 1-kHz pace
        read_s = 20.0 + k * 1e-3
        since = late_since(since, True, read_s)
    assert resync_due(since, read_s) and read_s - since > RESYNC_AFTER_S
