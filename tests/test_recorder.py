"""MCAP recordings in the ROS 2 profile, checked by two independent readers."""

import io
import re
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from osor_record.msgdefs import MessageDefinitionError, message_definition, type_hash
from osor_record.scan import RecordingReadError
from osor_record.summary import summarize
from osor_record.writer import QosSpec, RecordingError, Ros2McapWriter

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def _joint_state_cdr(stamp_s: int) -> bytes:
    msgs = TYPESTORE.types
    header = msgs["std_msgs/msg/Header"](
        stamp=msgs["builtin_interfaces/msg/Time"](sec=stamp_s, nanosec=5), frame_id="palm_base"
    )
    msg = msgs["sensor_msgs/msg/JointState"](
        header=header,
        name=["a", "b"],
        position=np.array([0.5, 1.5]),
        velocity=np.array([0.0, 0.1]),
        effort=np.array([]),
    )
    return bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def test_schema_includes_every_dependency_once():
    text = message_definition("sensor_msgs/msg/Imu")
    assert text.startswith("# This is a message to hold data from an IMU")
    for dependency in (
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Quaternion",
        "geometry_msgs/Vector3",
    ):
        assert text.count(f"MSG: {dependency}\n") == 1
    assert type_hash("sensor_msgs/msg/JointState").startswith("RIHS01_")
    with pytest.raises(MessageDefinitionError, match=re.escape("no sensor_msgs/msg/NoSuchType.msg")):
        message_definition("sensor_msgs/msg/NoSuchType")


def test_written_file_reads_back_with_mcap_ros2_and_rosbags(tmp_path: Path):
    path = tmp_path / "run.mcap"
    writer = Ros2McapWriter(path)
    writer.add_topic("/osor/joint_states", "sensor_msgs/msg/JointState", [QosSpec()])
    for i in range(5):
        writer.write("/osor/joint_states", _joint_state_cdr(i), log_time_ns=1_000_000_000 * (i + 1))
    writer.close()

    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        decoded = [m for _, _, _, m in reader.iter_decoded_messages()]
        channel = next(iter(reader.get_summary().channels.values()))
    assert [m.header.stamp.sec for m in decoded] == [0, 1, 2, 3, 4]
    assert list(decoded[0].position) == [0.5, 1.5]
    assert channel.message_encoding == "cdr"
    assert "reliability: reliable" in channel.metadata["offered_qos_profiles"]
    assert "&id" not in channel.metadata["offered_qos_profiles"]

    with AnyReader([path]) as reader:
        (connection,) = reader.connections
        messages = [reader.deserialize(raw, connection.msgtype) for _, _, raw in reader.messages()]
    assert [m.header.frame_id for m in messages] == ["palm_base"] * 5

    (row,) = summarize(path)
    assert (row.topic, row.message_count, row.rate_hz) == ("/osor/joint_states", 5, pytest.approx(1.0))


def test_writer_refuses_unknown_topics_and_writes_after_close():
    writer = Ros2McapWriter(io.BytesIO(), compression="none")
    with pytest.raises(RecordingError, match="was not added"):
        writer.write("/nope", b"", 0)
    writer.close()
    with pytest.raises(RecordingError, match="closed"):
        writer.write("/nope", b"", 0)
    with pytest.raises(RecordingError, match="compression 'bz2'"):
        Ros2McapWriter(io.BytesIO(), compression="bz2")


def test_a_corrupt_or_truncated_file_gives_a_clear_error(tmp_path: Path):
    path = tmp_path / "run.mcap"
    writer = Ros2McapWriter(path)
    writer.add_topic("/osor/joint_states", "sensor_msgs/msg/JointState", [QosSpec()])
    for i in range(50):
        writer.write("/osor/joint_states", _joint_state_cdr(i), log_time_ns=i + 1)
    writer.close()
    data = path.read_bytes()
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all" * 10)
    with pytest.raises(RecordingReadError, match=re.escape("garbage.mcap: not an MCAP file")):
        summarize(garbage)
    with pytest.raises(RecordingReadError, match="No such file"):
        summarize(tmp_path / "missing.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    summary = summarize(cut)  # the summary section is cut off; the chunk before it is whole
    assert not summary.from_summary_section
    assert [(row.topic, row.message_count) for row in summary] == [("/osor/joint_states", 50)]
    assert "a record cut off at the end of the file" in summary.scan_stopped
