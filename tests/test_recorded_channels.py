"""Reading a few channels of a recording, and decoding them a channel at a time, against the
independent readers: mcap's own, and rosbags' deserialiser; also on a file written by rosbags."""

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from osor_analysis.analysis import AnalysisInputs, analyze
from osor_estimator import JointFrames
from osor_record.channels import read_channels, read_log_times
from osor_record.decode import decode_arrays, decode_imus, decode_joint_states
from osor_record.replay import ReplaySettings, recording_files, replay_topics
from osor_record.summary import summarize

from .recordings import record_session

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
MSG = TYPESTORE.types
SCRIPT = ((0.2, np.full(12, 70e3)), (1.6, np.full(12, 10e3)))
JOINTS = "/osor/joint_states"
PRESSURES = "/osor/chamber_pressures"
IMU = "/osor/imu/index_distal"


#: One worker runs this module, so its recorded session is made once, not on every worker.
pytestmark = pytest.mark.xdist_group("recorded_channels_session")


@pytest.fixture(scope="module")
def session(tmp_path_factory, sim_settings, kinematics):
    return record_session(
        tmp_path_factory.mktemp("channels") / "s.mcap", sim_settings, kinematics, seconds=3.0, script=SCRIPT
    )


def _rosbags(path: Path, topic: str) -> tuple[list[int], list]:
    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        pairs = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(connections=connections)]
    return [t for t, _ in pairs], [m for _, m in pairs]


def test_channels_read_through_the_indexes_equal_mcaps_own_reader(session):
    channels = read_channels(session.path, [JOINTS, IMU, "/not/recorded"])
    assert set(channels) == {JOINTS, IMU}
    for topic, messages in channels.items():
        with session.path.open("rb") as stream:
            reference = [m for _, _, m in make_reader(stream).iter_messages(topics=[topic])]
            assert messages.log_time_ns.tolist() == [m.log_time for m in reference]
            assert messages.rows is not None  # one length: the fixed-layout matrix
            assert messages.messages() == [m.data for m in reference]
    times = read_log_times(session.path)
    assert {topic: t.size for topic, t in times.items()} == session.messages


def test_a_file_without_its_summary_is_read_as_far_as_it_goes(session, tmp_path: Path):
    data = session.path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    channels = read_channels(cut, [JOINTS])
    complete = read_channels(session.path, [JOINTS])[JOINTS]
    n = len(channels[JOINTS])
    assert 0 < n < len(complete)
    assert np.array_equal(channels[JOINTS].rows, complete.rows[:n])
    assert read_log_times(cut)[JOINTS].tolist() == complete.log_time_ns[:n].tolist()


def test_the_fixed_layout_decoders_equal_rosbags(session):
    channels = read_channels(session.path, [JOINTS, PRESSURES, IMU])
    states = decode_joint_states(channels[JOINTS])
    _, reference = _rosbags(session.path, JOINTS)
    assert states.names == tuple(reference[0].name)
    assert np.array_equal(states.position, np.array([m.position for m in reference]), equal_nan=True)
    assert np.array_equal(states.velocity, np.array([m.velocity for m in reference]), equal_nan=True)
    assert states.stamp_ns.tolist() == [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in reference]
    _, reference = _rosbags(session.path, PRESSURES)
    assert np.array_equal(decode_arrays(channels[PRESSURES]), np.array([m.data for m in reference]))
    imus = decode_imus(channels[IMU])
    _, reference = _rosbags(session.path, IMU)
    accel = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for m in reference])
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in reference])
    assert np.array_equal(imus.linear_acceleration_m_s2, accel) and np.array_equal(imus.angular_velocity_rad_s, gyro)


def _serialize(message, type_name: str) -> bytes:
    return bytes(TYPESTORE.serialize_cdr(message, type_name))


def _reference_bag(folder: Path) -> Path:
    """A bag written by rosbags (not this project): joint states whose names, frame and length vary,
    pressures with a labelled layout, setpoints, and one message per stamp."""
    from osor_msgs_py.layout import JOINT_NAMES

    names = list(JOINT_NAMES)
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        joints = writer.add_connection(JOINTS, "sensor_msgs/msg/JointState", typestore=TYPESTORE)
        pressures = writer.add_connection(PRESSURES, "std_msgs/msg/Float64MultiArray", typestore=TYPESTORE)
        setpoints = writer.add_connection(
            "/osor/pressure_setpoints", "std_msgs/msg/Float64MultiArray", typestore=TYPESTORE
        )
        dimension = MSG["std_msgs/msg/MultiArrayDimension"](label="chamber", size=12, stride=12)
        layout = MSG["std_msgs/msg/MultiArrayLayout"](dim=[dimension], data_offset=0)
        array = MSG["std_msgs/msg/Float64MultiArray"]
        for k in range(400):
            t_ns = 1_000_000_000 + k * 5_000_000
            pressure = np.full(12, 50e3 if (k // 100) % 2 else 0.0)
            order = names if k % 3 else names[::-1]  # another publisher's order, and frame
            angle = np.deg2rad(np.arange(12.0) + k * 0.01)
            position = angle if k % 3 else np.ascontiguousarray(angle[::-1])
            stamp = MSG["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9)
            header = MSG["std_msgs/msg/Header"](stamp=stamp, frame_id="palm_base" if k % 3 else "hand")
            state = MSG["sensor_msgs/msg/JointState"](
                header=header, name=order, position=position, velocity=np.zeros(12), effort=np.array([])
            )
            writer.write(joints, t_ns, _serialize(state, "sensor_msgs/msg/JointState"))
            if k % 2 == 0:
                writer.write(
                    pressures, t_ns, _serialize(array(layout=layout, data=pressure), "std_msgs/msg/Float64MultiArray")
                )
            if k % 100 == 0:
                setpoint = np.full(12, 50e3 if (k // 100) % 2 else 0.0)
                writer.write(
                    setpoints, t_ns, _serialize(array(layout=layout, data=setpoint), "std_msgs/msg/Float64MultiArray")
                )
    return folder


def test_a_bag_written_by_rosbags_reads_decodes_and_analyses(tmp_path: Path, hand_model, kinematics):
    from osor_actuator import load_hysteresis

    bag = _reference_bag(tmp_path / "bag")
    (path,) = recording_files(bag)
    assert [(row.topic, row.message_count) for row in summarize(path)] == [
        (PRESSURES, 200),
        (JOINTS, 400),
        ("/osor/pressure_setpoints", 4),
    ]
    states = decode_joint_states(read_channels(path, [JOINTS])[JOINTS])
    _, reference = _rosbags(path, JOINTS)
    expected = np.array([m.position if m.name[0] == states.names[0] else m.position[::-1] for m in reference])
    assert np.array_equal(states.position, expected)  # every message in the first message's joint order
    topics = {t.recorded: t for t in replay_topics([path], ReplaySettings())}
    assert topics[JOINTS].qos.reliability == "reliable"
    inputs = AnalysisInputs(hand_model, load_hysteresis(), JointFrames.from_kinematics(kinematics))
    analysis = analyze(path, inputs, namespace="/osor", joints=["index_distal"])
    assert [(s.before_pa, s.after_pa) for s in analysis.steps] == [(0.0, 50e3), (50e3, 0.0), (0.0, 50e3)]
    assert {t.topic: t.messages for t in analysis.topics}[JOINTS] == 400
    assert analysis.tracking[0].samples == 200 and analysis.reestimation is None  # no IMU topics
