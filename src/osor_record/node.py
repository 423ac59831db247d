"""ROS 2 shell of the recorder: raw subscriptions to the graph's topics, written to MCAP.

Subscriptions are ``raw=True``, so the CDR bytes are written exactly as published (re-serialising
can add padding that strict readers reject). A topic's channel is registered with its first
message, using the QoS its publishers offer at that moment, as rosbag2 does.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from osor_msgs_py.names import RECORDER_NODE, TOPIC_TYPES
from osor_ros.params import declare_string, declare_string_list

from .writer import QosSpec, Ros2McapWriter

#: Deep enough that a 1 kHz topic survives a 100 ms executor stall without loss.
SUBSCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def message_class(type_name: str) -> type:
    """The Python class of 'pkg/msg/Type'."""
    package, interface, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{interface}"), name)


def _qos_spec(profile: QoSProfile) -> QosSpec:
    return QosSpec(
        history=profile.history.name.lower(),
        depth=profile.depth,
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
    )


class RecorderNode(Node):
    def __init__(self, **node_kwargs: object) -> None:
        super().__init__(RECORDER_NODE, **node_kwargs)
        path = declare_string(self, "path", "", "MCAP file to write (required)")
        if not path:
            raise ValueError(f"{RECORDER_NODE}: parameter 'path' is required")
        topics = declare_string_list(self, "topics", list(TOPIC_TYPES), "topics to record (default: every OSOR topic)")
        compression = declare_string(self, "compression", "zstd", "chunk compression: zstd, lz4 or none")
        unknown = [t for t in topics if t not in TOPIC_TYPES]
        if unknown:
            raise ValueError(f"{RECORDER_NODE}: cannot record {unknown}: not OSOR topics ({', '.join(TOPIC_TYPES)})")
        self.path = Path(path)
        self.writer = Ros2McapWriter(self.path, compression)
        for topic in topics:
            message_type = message_class(TOPIC_TYPES[topic])
            self.create_subscription(message_type, topic, self._callback(topic), SUBSCRIPTION_QOS, raw=True)
        self.get_logger().info(f"recording {len(topics)} topics to {self.path}")

    def _callback(self, topic: str):
        def record(cdr: bytes) -> None:
            if not self.writer.has_topic(topic):
                offered = [_qos_spec(info.qos_profile) for info in self.get_publishers_info_by_topic(topic)]
                self.writer.add_topic(topic, TOPIC_TYPES[topic], offered or [QosSpec()])
            self.writer.write(topic, cdr, self.get_clock().now().nanoseconds)

        return record

    def close(self) -> int:
        """Finalise the MCAP file; returns the number of messages written."""
        self.writer.close()
        self.get_logger().info(f"wrote {self.writer.message_count} messages to {self.path}")
        return self.writer.message_count
