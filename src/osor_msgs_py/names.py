"""Topic, service, node and frame names of the OSOR graph, all under one namespace."""

from __future__ import annotations

from .layout import IMU_NAMES

NAMESPACE = "/osor"

#: sensor_msgs/JointState: the 12 joint angles (rad) and velocities (rad/s) estimated from the IMUs.
JOINT_STATES_TOPIC = f"{NAMESPACE}/joint_states"
#: std_msgs/Float64MultiArray: 12 measured chamber pressures, gauge, Pa, in chamber order.
CHAMBER_PRESSURES_TOPIC = f"{NAMESPACE}/chamber_pressures"
#: std_msgs/Float64MultiArray: 12 commanded chamber pressures, gauge, Pa, in chamber order (input).
PRESSURE_COMMAND_TOPIC = f"{NAMESPACE}/pressure_command"
#: std_msgs/Float64MultiArray: the setpoints the driver actually sent, after clamping (latched).
PRESSURE_SETPOINTS_TOPIC = f"{NAMESPACE}/pressure_setpoints"
#: std_srvs/Trigger: vent every chamber and refuse commands until ENABLE_SERVICE releases the latch.
ESTOP_SERVICE = f"{NAMESPACE}/estop"
#: std_srvs/SetBool: true releases the e-stop latch (and a latched hardware fault), false engages it.
ENABLE_SERVICE = f"{NAMESPACE}/enable"
#: diagnostic_msgs/DiagnosticArray, the ROS-wide diagnostics topic.
DIAGNOSTICS_TOPIC = "/diagnostics"

IMU_TOPIC_PREFIX = f"{NAMESPACE}/imu"


def imu_topic(imu_name: str) -> str:
    """sensor_msgs/Imu topic of one IMU; its frame_id is the IMU name."""
    return f"{IMU_TOPIC_PREFIX}/{imu_name}"


IMU_TOPICS: tuple[str, ...] = tuple(imu_topic(name) for name in IMU_NAMES)

GESTURE_SERVICE_PREFIX = f"{NAMESPACE}/gestures"
#: std_srvs/Trigger: the response message lists the gesture names, comma separated.
GESTURE_LIST_SERVICE = f"{GESTURE_SERVICE_PREFIX}/list"


def gesture_service(gesture_name: str) -> str:
    """std_srvs/Trigger service that moves the hand to one named gesture."""
    return f"{GESTURE_SERVICE_PREFIX}/{gesture_name}"


DRIVER_NODE = "osor_driver"
GESTURES_NODE = "osor_gestures"
RECORDER_NODE = "osor_recorder"
DEMO_NODE = "osor_demo"

#: Frame of the JointState header: the palm base segment.
HAND_FRAME = "palm_base"

#: The driver's sensor streams (REP 2003 sensor data: consumers subscribe with qos.SENSOR_CONSUMER_QOS).
SENSOR_TOPICS: tuple[str, ...] = (JOINT_STATES_TOPIC, CHAMBER_PRESSURES_TOPIC, *IMU_TOPICS)

#: Every topic the graph publishes, with its ROS type, e.g. for the recorder.
TOPIC_TYPES: dict[str, str] = {
    JOINT_STATES_TOPIC: "sensor_msgs/msg/JointState",
    CHAMBER_PRESSURES_TOPIC: "std_msgs/msg/Float64MultiArray",
    PRESSURE_COMMAND_TOPIC: "std_msgs/msg/Float64MultiArray",
    PRESSURE_SETPOINTS_TOPIC: "std_msgs/msg/Float64MultiArray",
    DIAGNOSTICS_TOPIC: "diagnostic_msgs/msg/DiagnosticArray",
    **{topic: "sensor_msgs/msg/Imu" for topic in IMU_TOPICS},
}
