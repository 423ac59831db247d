"""MCAP writer for ROS 2 topics, in the layout rosbag2's MCAP storage plugin writes.

Header profile ``ros2``; one ``ros2msg`` schema per type (with dependencies); one channel per topic
with ``cdr`` encoding and metadata ``offered_qos_profiles`` (YAML, rosbag2 v9 style) and
``topic_type_hash``. Messages are the exact CDR bytes received (rclpy ``raw=True``), so strict
readers see what the publisher sent. Times are integers passed in; nothing reads a clock here.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from itertools import repeat
from pathlib import Path
from typing import BinaryIO

import yaml
from mcap.writer import CompressionType, Writer

from .msgdefs import message_definition, type_hash

COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class RecordingError(RuntimeError):
    """A recording that cannot be written as asked."""


@dataclass(frozen=True)
class QosSpec:
    """One offered QoS profile, in rosbag2's metadata vocabulary."""

    history: str = "keep_last"  # keep_last | keep_all
    depth: int = 10
    reliability: str = "reliable"  # reliable | best_effort
    durability: str = "volatile"  # volatile | transient_local

    def as_rosbag2(self) -> dict[str, object]:
        infinite = {"sec": 2147483647, "nsec": 4294967295}
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": infinite,
            "lifespan": infinite,
            "liveliness": "automatic",
            "liveliness_lease_duration": infinite,
            "avoid_ros_namespace_conventions": False,
        }


class _PlainDumper(yaml.SafeDumper):
    """Writes repeated values in full: no YAML anchors or aliases in channel metadata."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def qos_yaml(profiles: list[QosSpec]) -> str:
    """``offered_qos_profiles`` metadata value for a channel."""
    return yaml.dump([p.as_rosbag2() for p in profiles], Dumper=_PlainDumper, sort_keys=False)


class Ros2McapWriter:
    """Explicit lifecycle: construct (writes the header), add topics, write messages, close.

    Each chunk holds the messages of one chunk group (``chunk_group(topic)``; by default each topic
    is a group): a reader of some topics (an analysis of one joint reads joint states and
    pressures, not 13 IMUs) decompresses only their chunks, found through the chunk indexes. Chunks
    of different groups overlap in time, which indexed readers (mcap's, rosbag2's, rosbags') merge
    by log time. A group's messages wait in memory until :meth:`flush` or until they fill
    ``chunk_bytes``.

    I/O errors (a full disk) come out as OSError from whichever call met them; :meth:`abandon` then
    gives the file up, leaving what was written for ``osor recover``."""

    def __init__(
        self,
        output: Path | BinaryIO,
        compression: str = "zstd",
        *,
        chunk_bytes: int = 1 << 20,
        chunk_group: Callable[[str], str] = str,
    ) -> None:
        if compression not in COMPRESSION:
            raise RecordingError(f"compression {compression!r} is not one of {', '.join(COMPRESSION)}")
        if isinstance(output, Path):
            self._stream: BinaryIO = output.open("wb")
            self._owns_stream = True
        else:
            self._stream, self._owns_stream = output, False
        self._chunk_bytes, self._chunk_group = chunk_bytes, chunk_group
        # Chunks are closed here, one chunk group at a time: mcap's own size limit is never reached.
        self._writer = Writer(self._stream, chunk_size=1 << 62, compression=COMPRESSION[compression])
        self._writer.start(profile="ros2", library="osor_record")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        #: Per chunk group, messages not yet in a chunk: (channel, log time, publish time, sequence, data).
        self._pending: dict[str, list[tuple[int, int, int, int, bytes]]] = {}
        self._pending_bytes: dict[str, int] = {}
        self._group: dict[int, str] = {}  # of each channel
        self.message_count = 0
        self._closed = False

    @property
    def bytes_written(self) -> int:
        """What has reached the output so far (messages not yet in a chunk not included)."""
        return self._stream.tell()

    def add_topic(self, topic: str, type_name: str, offered_qos: list[QosSpec]) -> None:
        """Register ``topic`` of ``type_name`` (e.g. 'sensor_msgs/msg/Imu'); idempotent."""
        if topic in self._channels:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=message_definition(type_name).encode()
            )
        channel_id = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos_yaml(offered_qos), "topic_type_hash": type_hash(type_name)},
        )
        self._channels[topic] = channel_id
        self._sequence[channel_id] = 0
        group = self._group[channel_id] = self._chunk_group(topic)
        self._pending.setdefault(group, [])
        self._pending_bytes.setdefault(group, 0)

    def has_topic(self, topic: str) -> bool:
        return topic in self._channels

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """A named set of strings (MCAP Metadata record), e.g. the software's version."""
        self._writer.add_metadata(name, values)

    def add_attachment(self, name: str, data: bytes, media_type: str = "application/yaml", time_ns: int = 0) -> None:
        """A file carried in the recording (MCAP Attachment record), e.g. the configuration used."""
        self._writer.add_attachment(time_ns, time_ns, name, media_type, data)

    def write(self, topic: str, cdr: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Add one serialized message of a registered topic."""
        self.write_batch(topic, [cdr], [log_time_ns], None if publish_time_ns is None else [publish_time_ns])

    def write_batch(
        self, topic: str, cdrs: list[bytes], log_times_ns: list[int], publish_times_ns: list[int] | None = None
    ) -> None:
        """Add serialized messages of one registered topic, in order (publish times default to
        the log times)."""
        if self._closed:
            raise RecordingError("recording is closed")
        channel_id = self._channels.get(topic)
        if channel_id is None:
            raise RecordingError(f"topic {topic!r} was not added to the recording")
        first = self._sequence[channel_id] + 1
        sequences = range(first, first + len(cdrs))
        publish_times_ns = publish_times_ns or log_times_ns
        if len(log_times_ns) != len(cdrs) or len(publish_times_ns) != len(cdrs):
            raise ValueError(  # a caller's bug, not a recording that cannot be written
                f"{len(cdrs)} messages for {topic!r} with {len(log_times_ns)} log times "
                f"and {len(publish_times_ns)} publish times"
            )
        group = self._group[channel_id]
        self._pending[group].extend(zip(repeat(channel_id), log_times_ns, publish_times_ns, sequences, cdrs))
        self._sequence[channel_id] += len(cdrs)
        self.message_count += len(cdrs)
        self._pending_bytes[group] += sum(map(len, cdrs))
        if self._pending_bytes[group] >= self._chunk_bytes:
            self._write_chunk(group)

    def _write_chunk(self, group: str) -> None:
        """The group's pending messages as one chunk (with its message indexes), handed to the OS."""
        pending, add = self._pending[group], self._writer.add_message
        self._pending[group], self._pending_bytes[group] = [], 0
        for channel_id, log_time_ns, publish_time_ns, sequence, cdr in pending:
            add(channel_id=channel_id, log_time=log_time_ns, publish_time=publish_time_ns, data=cdr, sequence=sequence)
        self._writer.flush()

    def flush(self) -> None:
        """Close every chunk in progress and hand everything to the OS: a kill loses nothing before this."""
        for group, pending in self._pending.items():
            if pending:
                self._write_chunk(group)
        self._writer.flush()

    def close(self) -> None:
        """Write the summary and footer; the file is complete only after this."""
        if self._closed:
            return
        self.flush()
        self._closed = True
        self._writer.finish()
        if self._owns_stream:
            self._stream.close()

    def abandon(self) -> None:
        """Give the file up after a failed write: close it as it is, unfinished."""
        self._closed = True
        if self._owns_stream:
            with contextlib.suppress(OSError):
                self._stream.close()
