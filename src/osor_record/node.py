"""ROS 2 shell of the recorder: raw subscriptions to the graph's topics, written to MCAP
(``recording.py`` decides what, where and how).

Subscriptions are ``raw=True``, so the CDR bytes are written exactly as published (re-serialising
can add padding that strict readers reject). They belong to a second node that no executor spins:
the recording thread takes what has arrived on all of them every ``TAKE_PERIOD_S`` and writes it,
so a message costs a take and a write, not a pass through the executor and a Python callback (a
third of the cost at 15 kHz), and the log time is when DDS received it. Writing never happens on
the executor's thread, so a slow disk cannot hold up the graph's other nodes either. The
contract's topics are subscribed from the start,
with the QoS the contract gives them (latched topics transient local, so their last message is
recorded however late the recorder starts); any other topic that matches the patterns is
subscribed once a publisher of it appears, with the QoS its publishers offer. A topic's channel is
registered with its first message, with the QoS its publishers offer at that moment, as rosbag2
does. A failed write stops the recording, with one error on the log and on /diagnostics; it never
raises into the executor, so it cannot stop the graph.

    osor-recorder --ros-args -p path:=run.mcap [-p topics:='["*", "/diagnostics"]']
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.subscription import Subscription

from osor_config import ConfigError
from osor_msgs_py.convert import stamp_from_ns
from osor_msgs_py.names import (
    DEFAULT_NAMESPACE,
    DIAGNOSTICS_TOPIC,
    HARDWARE_ID,
    LATCHED_TOPICS,
    RECORDER_NODE,
    TOPIC_TYPES,
)
from osor_msgs_py.qos import DIAGNOSTICS_QOS
from osor_ros.params import declare_parameters, file_overrides
from osor_ros.spin import spin_until_stopped

from .parameters import RECORDER_PARAMETERS
from .recording import QUEUE_DEPTH, Recording, RecordingSettings, check_output, subscription_qos, wanted
from .ros_types import message_class, qos_profile, qos_spec
from .writer import QosSpec, RecordingError

DISCOVERY_PERIOD_S = 1.0  # how often the graph is looked at for topics that appeared
#: How often the recording thread takes what arrived: 10 messages of a 1 kHz topic, far below the
#: subscriptions' depth (QUEUE_DEPTH).
TAKE_PERIOD_S = 0.01


class RecorderNode(Node):
    def __init__(
        self, *, namespace: str = DEFAULT_NAMESPACE, metadata: dict | None = None, **node_kwargs: object
    ) -> None:
        super().__init__(RECORDER_NODE, namespace=namespace, **node_kwargs)
        values = declare_parameters(self, RECORDER_PARAMETERS)
        where = self.get_fully_qualified_name()
        if not values["path"]:
            raise ConfigError(f"{where}: parameter 'path' is required")
        self.path = Path(values["path"])
        check_output(self.path, values["overwrite"])
        self._include = tuple(self._absolute(p) for p in values["topics"] if p)
        self._exclude = tuple(self._absolute(p) for p in values["exclude"] if p)
        attachments = tuple((Path(p).name, Path(p).read_bytes()) for p in values["attachments"] if p)
        settings = RecordingSettings(
            path=self.path,
            compression=values["compression"],
            chunk_seconds=values["chunk_seconds"],
            split_bytes=round(values["split_size_mb"] * 1e6) if values["split_size_mb"] else None,
            split_seconds=values["split_duration_s"] or None,
            include=self._include,
            exclude=self._exclude,
            metadata=metadata or {},
            attachments=attachments,
        )
        self.recording = Recording(settings)
        # Log times: when DDS received the message (the system clock); with use_sim_time, the
        # node's clock when the recording thread takes it.
        self._simulated_time = bool(self.get_parameter("use_sim_time").value)
        self._reported_failure = False
        self._subscribed: set[str] = set()
        self._inbox = rclpy.create_node(
            f"{RECORDER_NODE}_inbox",
            namespace=namespace,
            context=self.context,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._takes: tuple[tuple[str, str, Subscription], ...] = ()  # replaced whole when a topic is added
        for topic, type_name in TOPIC_TYPES.items():
            latched = topic in LATCHED_TOPICS
            contract_qos = QosSpec(depth=1, durability="transient_local") if latched else QosSpec(depth=QUEUE_DEPTH)
            self._subscribe(self.resolve_topic_name(topic), type_name, contract_qos)
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self.create_timer(DISCOVERY_PERIOD_S, self._discover)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(
            f"recording {', '.join(self._include)} to {self.recording.files[-1] if self.recording.files else self.path}"
        )
        self._report_failure()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._record, name="recorder", daemon=True)
        self._thread.start()

    def _absolute(self, pattern: str) -> str:
        """A pattern relative to the graph's namespace unless it starts with '/'."""
        return pattern if pattern.startswith("/") else f"{self.get_namespace().rstrip('/')}/{pattern}"

    def _subscribe(self, topic: str, type_name: str, qos: QosSpec) -> None:
        if topic in self._subscribed or not wanted(topic, self._include, self._exclude):
            return
        try:
            message_type = message_class(type_name)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f"not recording {topic}: its type {type_name} is not installed")
            self._subscribed.add(topic)
            return
        self._subscribed.add(topic)
        subscription = self._inbox.create_subscription(
            message_type, topic, _taken_by_the_recording_thread, qos_profile(qos), raw=True
        )
        self._takes = (*self._takes, (topic, type_name, subscription))

    def _discover(self) -> None:
        """Subscribe to topics that appeared and match, with the QoS their publishers offer."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscribed or not types or not wanted(topic, self._include, self._exclude):
                continue
            offered = [qos_spec(info.qos_profile) for info in self.get_publishers_info_by_topic(topic)]
            if offered:
                self._subscribe(topic, types[0], subscription_qos(offered))

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds if self._simulated_time else time.time_ns()

    def _record(self) -> None:
        """The recording thread: take and write what arrived, close chunks on time, until stopped."""
        while not self._stop.wait(TAKE_PERIOD_S):
            self._take_all()
            self.recording.tick(self._now_ns())
            self._report_failure()
        self._take_all()

    def _take_all(self) -> None:
        recording = self.recording
        for topic, type_name, subscription in self._takes:
            cdrs, log_times_ns = [], []
            with subscription.handle:
                while (taken := subscription.handle.take_message(subscription.msg_type, True)) is not None:
                    cdrs.append(taken[0])
                    log_times_ns.append(self._now_ns() if self._simulated_time else taken[1]["received_timestamp"])
            if not cdrs:
                continue
            if not recording.has_topic(topic):
                offered = [qos_spec(info.qos_profile) for info in self.get_publishers_info_by_topic(topic)]
                recording.add_topic(topic, type_name, offered or [QosSpec()])
            recording.write_batch(topic, cdrs, log_times_ns)

    def _report_failure(self) -> None:
        if self.recording.failed and not self._reported_failure:
            self._reported_failure = True
            self.get_logger().error(f"{self.recording.failed}; the graph goes on unrecorded")

    def _publish_diagnostics(self) -> None:
        recording = self.recording
        if recording.failed:
            level, message = DiagnosticStatus.ERROR, recording.failed
        else:
            level, message = DiagnosticStatus.OK, f"recording to {recording.files[-1]}"
        msg = DiagnosticArray()
        msg.header.stamp = stamp_from_ns(self.get_clock().now().nanoseconds)
        msg.status = [
            DiagnosticStatus(
                level=level,
                name=f"{self.get_fully_qualified_name()}: recording",
                message=message,
                hardware_id=HARDWARE_ID,
                values=[
                    KeyValue(key="messages", value=str(recording.messages)),
                    KeyValue(key="dropped_after_a_failure", value=str(recording.dropped)),
                    KeyValue(key="files", value=" ".join(str(f) for f in recording.files)),
                    KeyValue(key="topics", value=str(len(self._subscribed))),
                ],
            )
        ]
        self._diagnostics.publish(msg)

    def close(self) -> int:
        """Write what has arrived and finish the file in progress; returns the number of messages written."""
        if self._thread.is_alive():
            self._stop.set()
            self._thread.join()
        self.recording.close()
        self._report_failure()
        if not self.recording.failed:
            files = ", ".join(str(f) for f in self.recording.files)
            self.get_logger().info(f"wrote {self.recording.messages} messages to {files}")
        return self.recording.messages

    def destroy_node(self) -> None:
        self._inbox.destroy_node()
        super().destroy_node()


def _taken_by_the_recording_thread(_message: bytes) -> None:
    """The inbox's subscriptions are never spun: the recording thread takes their messages."""


def main(args: list[str] | None = None) -> int:
    """Run the recorder alone, e.g. ``osor-recorder --ros-args -p path:=run.mcap``; Ctrl-C finalises the file."""
    rclpy.init(args=args)
    node = None
    try:
        node = RecorderNode(parameter_overrides=file_overrides(args, RECORDER_NODE, RECORDER_PARAMETERS))
        spin_until_stopped(node)
    except (ValueError, RecordingError, OSError) as error:  # configuration, an unwritable path
        print(f"osor-recorder: {error}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node is not None and node.recording.failed else 0


if __name__ == "__main__":
    sys.exit(main())
