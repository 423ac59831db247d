"""Per topic: how many messages, at what rate, and where the stream went quiet.

Counts come from the summary section (``osor_record.summary``); gaps need every log time, which the
message indexes hold without a chunk being decompressed. A gap is an interval longer than
``GAP_FACTOR`` times the topic's median interval; topics published on change (the latched state,
/diagnostics) show their longest interval, which is not a fault.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GAP_FACTOR = 3.0


@dataclass(frozen=True)
class TopicStats:
    topic: str
    type_name: str
    messages: int
    rate_hz: float  # mean over the topic's own span
    median_interval_s: float
    longest_interval_s: float
    longest_interval_at_s: float  # where it starts, s from the recording's start
    gaps: int  # intervals longer than GAP_FACTOR medians


def topic_stats(topic: str, type_name: str, log_time_ns: np.ndarray, start_ns: int) -> TopicStats:
    """The statistics of one topic's log times."""
    n = int(log_time_ns.size)
    if n < 2:
        return TopicStats(topic, type_name, n, 0.0, 0.0, 0.0, 0.0, 0)
    intervals = np.diff(log_time_ns) * 1e-9
    median = float(np.median(intervals))
    longest = int(np.argmax(intervals))
    span_s = (log_time_ns[-1] - log_time_ns[0]) * 1e-9
    return TopicStats(
        topic,
        type_name,
        n,
        (n - 1) / span_s if span_s > 0 else 0.0,
        median,
        float(intervals[longest]),
        (log_time_ns[longest] - start_ns) * 1e-9,
        int(np.count_nonzero(intervals > GAP_FACTOR * median)) if median > 0 else 0,
    )
