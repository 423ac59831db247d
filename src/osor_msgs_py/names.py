"""Topic, service and node names of the OSOR graph.

Every name but ``/diagnostics`` is relative, resolved in the namespace the graph runs under:
``/osor`` by default, another for each hand of a bimanual setup (``osor up --namespace left_hand``
gives ``/left_hand/joint_states``, ``/left_hand/driver``, ...). Outside the graph, for instance in a
user's node in the root namespace, :func:`qualified` gives the absolute name.
"""

from __future__ import annotations

import re

from .layout import IMU_NAMES

DEFAULT_NAMESPACE = "/osor"

#: sensor_msgs/JointState: the 12 joint angles (rad) and velocities (rad/s) estimated from the IMUs;
#: NaN for a joint that is not measured (an IMU of it failed; /diagnostics names it).
JOINT_STATES_TOPIC = "joint_states"
#: std_msgs/Float64MultiArray: 12 measured chamber pressures, gauge, Pa, in chamber order.
CHAMBER_PRESSURES_TOPIC = "chamber_pressures"
#: std_msgs/Float64MultiArray: 12 commanded chamber pressures, gauge, Pa, in chamber order (input).
PRESSURE_COMMAND_TOPIC = "pressure_command"
#: std_msgs/Float64MultiArray: the setpoints in force on the controller (latched): what the driver
#: last sent, slew-limited, or 0 Pa after a vent.
PRESSURE_SETPOINTS_TOPIC = "pressure_setpoints"
#: visualization_msgs/MarkerArray: the hand's segments at the measured joint angles (line strips in
#: HAND_FRAME, for RViz and Foxglove), at most 20 Hz and only while someone subscribes; a finger
#: with an unmeasured joint is left out. Not recorded: it is drawn from joint_states.
HAND_MARKERS_TOPIC = "hand_markers"
#: diagnostic_msgs/DiagnosticStatus (latched): whether the driver accepts commands, and why not.
DRIVER_STATE_TOPIC = "driver_state"
#: std_srvs/Trigger: vent every chamber and refuse commands until ENABLE_SERVICE releases the latch.
ESTOP_SERVICE = "estop"
#: std_srvs/SetBool: true releases the e-stop latch (and a latched hardware fault), false engages it.
ENABLE_SERVICE = "enable"
#: diagnostic_msgs/DiagnosticArray, the ROS-wide diagnostics topic (absolute).
DIAGNOSTICS_TOPIC = "/diagnostics"
#: ``hardware_id`` of every DiagnosticStatus the graph publishes.
HARDWARE_ID = "osor_hand"

IMU_TOPIC_PREFIX = "imu"


def imu_topic(imu_name: str) -> str:
    """sensor_msgs/Imu topic of one IMU; its frame_id is the IMU name."""
    return f"{IMU_TOPIC_PREFIX}/{imu_name}"


IMU_TOPICS: tuple[str, ...] = tuple(imu_topic(name) for name in IMU_NAMES)

GESTURE_SERVICE_PREFIX = "gestures"
#: std_srvs/Trigger: the response message lists the gesture and sequence names, comma separated.
GESTURE_LIST_SERVICE = f"{GESTURE_SERVICE_PREFIX}/list"
#: std_msgs/String (input): a gesture's (or sequence's) name moves the hand there, as its Trigger
#: service would, without an answer (the gesture node logs it).
GESTURE_COMMAND_TOPIC = f"{GESTURE_SERVICE_PREFIX}/command"


def gesture_service(gesture_name: str) -> str:
    """std_srvs/Trigger service that moves the hand to one named gesture (or through a sequence)."""
    return f"{GESTURE_SERVICE_PREFIX}/{gesture_name}"


DRIVER_NODE = "driver"
GESTURES_NODE = "gestures"
RECORDER_NODE = "recorder"
DEMO_NODE = "demo"

#: Frame of the JointState header: the palm base segment.
HAND_FRAME = "palm_base"

#: The driver's sensor streams (REP 2003 sensor data: consumers subscribe with qos.SENSOR_CONSUMER_QOS).
SENSOR_TOPICS: tuple[str, ...] = (JOINT_STATES_TOPIC, CHAMBER_PRESSURES_TOPIC, *IMU_TOPICS)

#: Topics published latched (transient local): a late subscriber gets the last message.
LATCHED_TOPICS: tuple[str, ...] = (PRESSURE_SETPOINTS_TOPIC, DRIVER_STATE_TOPIC)

#: Every topic the graph publishes, with its ROS type, e.g. for the recorder.
TOPIC_TYPES: dict[str, str] = {
    JOINT_STATES_TOPIC: "sensor_msgs/msg/JointState",
    CHAMBER_PRESSURES_TOPIC: "std_msgs/msg/Float64MultiArray",
    PRESSURE_COMMAND_TOPIC: "std_msgs/msg/Float64MultiArray",
    GESTURE_COMMAND_TOPIC: "std_msgs/msg/String",
    PRESSURE_SETPOINTS_TOPIC: "std_msgs/msg/Float64MultiArray",
    DRIVER_STATE_TOPIC: "diagnostic_msgs/msg/DiagnosticStatus",
    DIAGNOSTICS_TOPIC: "diagnostic_msgs/msg/DiagnosticArray",
    **{topic: "sensor_msgs/msg/Imu" for topic in IMU_TOPICS},
}

_NAMESPACE = re.compile(r"^(/[A-Za-z][A-Za-z0-9_]*)+$")


def check_namespace(namespace: str) -> str:
    """``namespace`` as an absolute ROS namespace ("left_hand" -> "/left_hand"); ValueError if invalid."""
    absolute = namespace if namespace.startswith("/") else f"/{namespace}"
    if not _NAMESPACE.match(absolute) or "__" in absolute:
        raise ValueError(
            f"namespace {namespace!r} is not a ROS namespace: tokens of letters, digits and '_', each starting "
            "with a letter, separated by '/'"
        )
    return absolute


def qualified(name: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """The absolute name of a graph name under ``namespace`` (absolute names stay as they are)."""
    return name if name.startswith("/") else f"{check_namespace(namespace)}/{name}"
