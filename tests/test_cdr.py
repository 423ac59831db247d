"""The driver's CDR templates against rclpy's own serializer, and against a strict reader (rosbags)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from osor_msgs_py.cdr import ChamberArrayCdr, ImuCdr, ImuDecodeError, JointStateCdr, decode_imu
from osor_msgs_py.convert import chamber_array_msg, imu_msg, joint_state_msg
from osor_msgs_py.layout import IMU_NAMES

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)
STAMPS = st.integers(0, (2**31 - 1) * 1_000_000_000)  # builtin_interfaces/Time: int32 seconds


def twelve():
    return arrays(np.float64, 12, elements=FINITE)


def three():
    return arrays(np.float64, 3, elements=FINITE)


def _same_message(cdr: bytes, expected: object) -> None:
    """rclpy reads our bytes as the message it builds, and our bytes are as long as its own (bytes
    cannot be compared: rclpy leaves its alignment padding uninitialised, and may pad the end)."""
    assert deserialize_message(cdr, type(expected)) == expected
    assert len(serialize_message(expected)) >= len(cdr)


@settings(max_examples=50)
@given(STAMPS, twelve(), twelve())
def test_joint_state_bytes_are_the_message_rclpy_builds(stamp_ns, position, velocity):
    cdr = JointStateCdr().encode(stamp_ns, position, velocity)
    _same_message(cdr, joint_state_msg(stamp_ns, position, velocity))


@settings(max_examples=50)
@given(twelve())
def test_chamber_array_bytes_are_the_message_rclpy_builds(values):
    _same_message(ChamberArrayCdr().encode(values), chamber_array_msg(values))


@settings(max_examples=50)
@given(st.sampled_from(IMU_NAMES), STAMPS, three(), three(), st.none() | arrays(np.float64, 4, elements=FINITE))
def test_imu_bytes_are_the_message_rclpy_builds(name, stamp_ns, accel, gyro, orientation):
    cdr = ImuCdr(name).encode(stamp_ns, accel, gyro, orientation)
    _same_message(cdr, imu_msg(stamp_ns, name, accel, gyro, orientation))


@pytest.mark.parametrize(
    ("cdr", "type_name"),
    [
        (JointStateCdr().encode(1_500_000_000, np.arange(12.0), -np.arange(12.0)), "sensor_msgs/msg/JointState"),
        (ChamberArrayCdr().encode(np.arange(12.0) * 1e3), "std_msgs/msg/Float64MultiArray"),
        (ImuCdr("thumb_distal").encode(7, np.ones(3), np.zeros(3)), "sensor_msgs/msg/Imu"),
    ],
)
def test_a_strict_reader_takes_every_template(cdr, type_name):
    message = TYPESTORE.deserialize_cdr(cdr, type_name)
    assert TYPESTORE.serialize_cdr(message, type_name) == cdr  # nothing left over, nothing missing


def test_templates_are_not_changed_by_encoding():
    encoder = JointStateCdr()
    first = encoder.encode(1, np.ones(12), np.ones(12))
    encoder.encode(2, np.zeros(12), np.zeros(12))
    assert encoder.encode(1, np.ones(12), np.ones(12)) == first
    assert isinstance(deserialize_message(first, JointState), JointState)
    assert isinstance(deserialize_message(ChamberArrayCdr().encode(np.ones(12)), Float64MultiArray), Float64MultiArray)
    assert isinstance(deserialize_message(ImuCdr("palm_base").encode(0, np.ones(3), np.ones(3)), Imu), Imu)


@settings(max_examples=50)
@given(st.sampled_from(IMU_NAMES), STAMPS, three(), three(), st.none() | arrays(np.float64, 4, elements=FINITE))
def test_an_imu_reads_back_as_it_was_written(name, stamp_ns, accel, gyro, orientation):
    sample = decode_imu(ImuCdr(name).encode(stamp_ns, accel, gyro, orientation))
    assert (sample.stamp_ns, sample.frame_id) == (stamp_ns, name)
    np.testing.assert_array_equal(sample.linear_acceleration_m_s2, accel)
    np.testing.assert_array_equal(sample.angular_velocity_rad_s, gyro)
    if orientation is None:
        assert sample.orientation_wxyz is None
    else:
        np.testing.assert_array_equal(sample.orientation_wxyz, orientation)


@pytest.mark.parametrize("cut", [0, 3, 20, 60])
def test_a_truncated_imu_is_a_clear_error(cut):
    cdr = ImuCdr("palm_base").encode(1, np.ones(3), np.ones(3))
    with pytest.raises(ImuDecodeError):
        decode_imu(cdr[:cut])
