"""Conversions between numpy arrays (contract order, SI units) and standard ROS messages.

Messages are built with ``array.array`` buffers so that filling a 12-element JointState costs a
memcpy, not a Python loop over elements.
"""

from __future__ import annotations

from array import array

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

from .layout import CHAMBER_DIMENSION_LABEL, CHAMBER_NAMES, JOINT_NAMES, NUM_CHAMBERS, NUM_JOINTS
from .names import HAND_FRAME


class ContractError(ValueError):
    """A message does not match the interface contract (wrong length, names or layout)."""


def _float64_array(values: np.ndarray) -> array:
    buffer = array("d")
    buffer.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return buffer


def stamp_from_ns(time_ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=time_ns // 1_000_000_000, nanosec=time_ns % 1_000_000_000)


def ns_from_stamp(stamp: Time) -> int:
    """Integer nanoseconds from a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def joint_state_msg(stamp_ns: int, position_rad: np.ndarray, velocity_rad_s: np.ndarray) -> JointState:
    """JointState with the 12 joints in contract order."""
    msg = JointState()
    msg.header.stamp = stamp_from_ns(stamp_ns)
    msg.header.frame_id = HAND_FRAME
    msg.name = list(JOINT_NAMES)
    msg.position = _float64_array(position_rad)
    msg.velocity = _float64_array(velocity_rad_s)
    return msg


def joint_positions_from_msg(msg: JointState) -> np.ndarray:
    """The 12 joint angles (rad) in contract order, whatever order the message lists them in."""
    if len(msg.name) != len(msg.position):
        raise ContractError(f"JointState has {len(msg.name)} names but {len(msg.position)} positions")
    by_name = dict(zip(msg.name, msg.position, strict=True))
    missing = [name for name in JOINT_NAMES if name not in by_name]
    if missing:
        raise ContractError(f"JointState lacks joints {missing}")
    return np.array([by_name[name] for name in JOINT_NAMES], dtype=np.float64)


def joint_state_to_arrays(msg: JointState) -> tuple[np.ndarray, np.ndarray]:
    """The 12 joint angles (rad) and rates (rad/s) in contract order; rates NaN if not sent."""
    position = joint_positions_from_msg(msg)
    if len(msg.velocity) != len(msg.name):
        return position, np.full(NUM_JOINTS, np.nan)
    if list(msg.name) == list(JOINT_NAMES):
        return position, np.asarray(msg.velocity, dtype=np.float64)
    by_name = dict(zip(msg.name, msg.velocity, strict=True))
    return position, np.array([by_name[name] for name in JOINT_NAMES], dtype=np.float64)


def hand_marker_array(strips: list[np.ndarray], stamp_ns: int) -> MarkerArray:
    """One LINE_STRIP marker per strip ((k, 3) points, m, in HAND_FRAME), ids in order."""
    markers = MarkerArray()
    for number, strip in enumerate(strips):
        marker = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, id=number, ns="osor_hand")
        marker.header.stamp = stamp_from_ns(stamp_ns)
        marker.header.frame_id = HAND_FRAME
        marker.pose.orientation.w = 1.0
        marker.scale.x = 0.004
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = 0.2, 0.45, 0.8, 1.0
        marker.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in strip]
        markers.markers.append(marker)
    return markers


def chamber_array_msg(values_pa: np.ndarray) -> Float64MultiArray:
    """Float64MultiArray of 12 chamber values (gauge Pa) with a one-dimensional 'chamber' layout."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=CHAMBER_DIMENSION_LABEL, size=NUM_CHAMBERS, stride=NUM_CHAMBERS)]
    msg.data = _float64_array(values_pa)
    return msg


def chamber_array_from_msg(msg: Float64MultiArray) -> np.ndarray:
    """The 12 chamber values of a Float64MultiArray; raises ContractError for any other length.

    The layout may be empty (as ``ros2 topic pub`` sends it) or the one-dimensional chamber layout.
    """
    data = np.asarray(msg.data, dtype=np.float64)
    if data.shape != (NUM_CHAMBERS,):
        raise ContractError(
            f"expected {NUM_CHAMBERS} chamber values in order {', '.join(CHAMBER_NAMES)}; got {data.size}"
        )
    dims = msg.layout.dim
    if len(dims) > 1 or (dims and dims[0].size != NUM_CHAMBERS):
        raise ContractError(f"expected an empty or one-dimensional layout of size {NUM_CHAMBERS}")
    return data


def imu_msg(
    stamp_ns: int,
    frame_id: str,
    linear_acceleration_m_s2: np.ndarray,
    angular_velocity_rad_s: np.ndarray,
    orientation_wxyz: np.ndarray | None = None,
) -> Imu:
    """sensor_msgs/Imu for a raw 6-axis sample; without ``orientation_wxyz`` (a fused world-from-sensor
    quaternion) the orientation is unknown (covariance[0] = -1, REP 145)."""
    msg = Imu()
    msg.header.stamp = stamp_from_ns(stamp_ns)
    msg.header.frame_id = frame_id
    if orientation_wxyz is None:
        msg.orientation_covariance[0] = -1.0
    else:
        w, x, y, z = (float(v) for v in orientation_wxyz)
        msg.orientation.w, msg.orientation.x, msg.orientation.y, msg.orientation.z = w, x, y, z
    ax, ay, az = (float(v) for v in linear_acceleration_m_s2)
    gx, gy, gz = (float(v) for v in angular_velocity_rad_s)
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = ax, ay, az
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = gx, gy, gz
    return msg
