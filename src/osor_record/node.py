"""ROS 2 shell of the recorder: raw subscriptions to the graph's topics, written to MCAP.

Subscriptions are ``raw=True``, so the CDR bytes are written exactly as published (re-serialising
can add padding that strict readers reject). A topic's channel is registered with its first
message, under its absolute name, using the QoS its publishers offer at that moment, as rosbag2
does. Latched topics are subscribed transient local, so their last message is recorded however
late the recorder starts.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from osor_config import ConfigError
from osor_msgs_py.names import DEFAULT_NAMESPACE, LATCHED_TOPICS, RECORDER_NODE, TOPIC_TYPES
from osor_msgs_py.qos import LATCHED_QOS
from osor_ros.params import declare_parameters, file_overrides
from osor_ros.spin import spin_until_stopped

from .parameters import RECORDER_PARAMETERS
from .writer import QosSpec, RecordingError, Ros2McapWriter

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
    def __init__(self, *, namespace: str = DEFAULT_NAMESPACE, **node_kwargs: object) -> None:
        super().__init__(RECORDER_NODE, namespace=namespace, **node_kwargs)
        values = declare_parameters(self, RECORDER_PARAMETERS)
        where = self.get_fully_qualified_name()
        if not values["path"]:
            raise ConfigError(f"{where}: parameter 'path' is required")
        unknown = [t for t in values["topics"] if t not in TOPIC_TYPES]
        if unknown:
            raise ConfigError(f"{where}: cannot record {unknown}: not OSOR topics ({', '.join(TOPIC_TYPES)})")
        self.path = Path(values["path"])
        self.writer = Ros2McapWriter(self.path, values["compression"])
        for topic in values["topics"]:
            message_type = message_class(TOPIC_TYPES[topic])
            qos = LATCHED_QOS if topic in LATCHED_TOPICS else SUBSCRIPTION_QOS
            absolute = self.resolve_topic_name(topic)
            self.create_subscription(message_type, topic, self._callback(absolute, TOPIC_TYPES[topic]), qos, raw=True)
        self.get_logger().info(f"recording {len(values['topics'])} topics to {self.path}")

    def _callback(self, topic: str, type_name: str):
        def record(cdr: bytes) -> None:
            if not self.writer.has_topic(topic):
                offered = [_qos_spec(info.qos_profile) for info in self.get_publishers_info_by_topic(topic)]
                self.writer.add_topic(topic, type_name, offered or [QosSpec()])
            self.writer.write(topic, cdr, self.get_clock().now().nanoseconds)

        return record

    def close(self) -> int:
        """Finalise the MCAP file; returns the number of messages written."""
        self.writer.close()
        self.get_logger().info(f"wrote {self.writer.message_count} messages to {self.path}")
        return self.writer.message_count


def main(args: list[str] | None = None) -> int:
    """Run the recorder alone, e.g. ``osor-recorder --ros-args -p path:=run.mcap``; Ctrl-C finalises the file."""
    rclpy.init(args=args)
    node = None
    try:
        node = RecorderNode(parameter_overrides=file_overrides(args, RECORDER_NODE, RECORDER_PARAMETERS))
        spin_until_stopped(node)
    except (ValueError, RecordingError) as error:  # configuration and parameter errors, an unwritable file
        print(f"osor-recorder: {error}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
