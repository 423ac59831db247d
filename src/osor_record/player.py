"""ROS 2 shell of replay: publishes a recording's messages on the schedule ``replay.py`` gives.

The messages go out as the CDR bytes recorded (``Publisher.publish`` takes bytes), each topic with
its recorded QoS. Timing runs against the monotonic clock, sleeping until each message is due (an
executor's timers would add their own jitter), while a reader thread keeps ``READ_AHEAD`` messages
ready: decompressing a chunk takes milliseconds, which would otherwise make its first messages
late. With ``clock_hz``, /clock (rosgraph_msgs/Clock, best effort, depth 1 as rclcpp's ClockQoS)
carries the recording's time at that rate, so nodes with ``use_sim_time`` run on it.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from osor_msgs_py.convert import stamp_from_ns

from .replay import ReplaySettings, ReplayTopic, Schedule, first_log_time, messages, replay_topics
from .ros_types import message_class, qos_profile

READ_AHEAD = 4096  # messages read ahead of the one due
#: How long a thread holding the GIL may keep a waking one waiting (Python's default is 5 ms).
GIL_SWITCH_INTERVAL_S = 0.0005
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


@dataclass
class ReplayResult:
    published: int = 0
    passes: int = 0
    lateness_s: list[float] = field(default_factory=list)  # publish time minus due time, per message

    def lateness_percentile_ms(self, q: float) -> float:
        return float(np.percentile(self.lateness_s, q) * 1e3) if self.lateness_s else float("nan")


class Player:
    """Publishers for the replayed topics of ``files``; :meth:`run` plays them."""

    def __init__(
        self,
        node: Node,
        files: list[Path],
        settings: ReplaySettings,
        *,
        clock_hz: float = 0.0,
        warn: Callable[[str], None] = print,
    ) -> None:
        self.files = files
        self.settings = settings
        self.topics: list[ReplayTopic] = []
        self._publishers = {}
        for topic in replay_topics(files, settings):
            try:
                message_type = message_class(topic.type_name)
            except (ImportError, AttributeError, ValueError):
                warn(f"not replaying {topic.recorded}: its type {topic.type_name} is not installed")
                continue
            self._publishers[topic.recorded] = node.create_publisher(
                message_type, topic.published, qos_profile(topic.qos)
            )
            self.topics.append(topic)
        self._clock = node.create_publisher(Clock, "/clock", CLOCK_QOS) if clock_hz > 0 else None
        self._clock_period_s = 1.0 / clock_hz if clock_hz > 0 else float("inf")
        self.node = node

    def subscribers(self, published_topic: str) -> int:
        """How many subscriptions match a replayed topic (to wait for them by condition)."""
        for topic in self.topics:
            if topic.published == published_topic:
                return self._publishers[topic.recorded].get_subscription_count()
        raise KeyError(published_topic)

    def run(self, stop: threading.Event) -> ReplayResult:
        """Play until the end (or forever with ``loop``) or until ``stop`` is set."""
        result = ReplayResult()
        first = first_log_time(self.files)
        if first is None or not self.topics:
            return result
        log_start_ns = first + round(self.settings.start_s * 1e9)
        sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
        schedule = Schedule(self.settings, time.monotonic(), log_start_ns)
        wanted = set(self._publishers)
        next_clock_s = time.monotonic()
        pass_offset_s = 0.0
        while not stop.is_set():
            last_log_ns = log_start_ns
            for log_time_ns, topic, data in _read_ahead(messages(self.files, wanted, log_start_ns), stop):
                due_s = schedule.wall_s(log_time_ns, pass_offset_s)
                next_clock_s = self._clock_until(
                    due_s, next_clock_s, schedule=schedule, pass_offset_s=pass_offset_s, stop=stop
                )
                if stop.is_set():
                    return result
                self._publishers[topic].publish(data)
                result.lateness_s.append(time.monotonic() - due_s)
                result.published += 1
                last_log_ns = log_time_ns
            result.passes += 1
            if not self.settings.loop:
                break
            pass_offset_s += max((last_log_ns - log_start_ns) * 1e-9 / self.settings.rate, self._min_pass_s())
        return result

    def _min_pass_s(self) -> float:
        """A pass lasts at least this long, so an empty or one-message replay does not spin."""
        return 0.1 / self.settings.rate

    def _clock_until(
        self, due_s: float, next_clock_s: float, *, schedule: Schedule, pass_offset_s: float, stop: threading.Event
    ) -> float:
        """Sleep until ``due_s``, publishing /clock ticks that fall before it; the next tick's time."""
        while self._clock is not None and next_clock_s <= due_s and not stop.is_set():
            _sleep_until(next_clock_s, stop)
            log_ns = schedule.log_ns(next_clock_s, pass_offset_s)
            self._clock.publish(Clock(clock=stamp_from_ns(max(log_ns, 0))))
            next_clock_s += self._clock_period_s
        _sleep_until(due_s, stop)
        return next_clock_s


_END = object()


def _read_ahead(source: Iterator[tuple[int, str, bytes]], stop: threading.Event) -> Iterator[tuple[int, str, bytes]]:
    """``source``'s items, read by a thread of its own up to READ_AHEAD ahead; its errors re-raised
    here. Ends early, for both threads, once ``stop`` is set."""
    ready: queue.Queue = queue.Queue(maxsize=READ_AHEAD)
    failure: list[Exception] = []

    def put(item: object) -> bool:
        while not stop.is_set():
            try:
                ready.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def read() -> None:
        try:
            for item in source:
                if not put(item):
                    return
        except Exception as error:  # handed to the consumer, which raises it
            failure.append(error)
        put(_END)

    reader = threading.Thread(target=read, name="replay-reader", daemon=True)
    reader.start()
    while not stop.is_set():
        try:
            item = ready.get(timeout=0.1)
        except queue.Empty:
            continue
        if item is _END:
            break
        yield item
    reader.join()
    if failure:
        raise failure[0]


def _sleep_until(wall_s: float, stop: threading.Event) -> None:
    remaining = wall_s - time.monotonic()
    if remaining > 0:
        stop.wait(remaining)
