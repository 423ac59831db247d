"""QoS profiles of the OSOR topics (with ``convert``, the part of the contract that imports ROS).

Everything is RELIABLE and VOLATILE so that ``ros2 topic echo``, ``ros2 bag record`` and a plain
``create_subscription(..., 10)`` all match without flags; depth bounds the queue so a slow
subscriber never grows memory. The latched topics (``names.LATCHED_TOPICS``: the setpoints in force
and the driver's state) are TRANSIENT_LOCAL, so a late joiner sees their last message.

Publishers and consumers follow REP 2003: a driver offers its sensor streams reliable, and their
consumers subscribe best effort (``SENSOR_CONSUMER_QOS``), which a reliable publisher serves too.
A reliable subscriber costs the driver a wake-up of Fast DDS's event thread per message and a
stream of acknowledgements (docs/realtime.md).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
COMMAND_QOS = STATE_QOS
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
DIAGNOSTICS_QOS = STATE_QOS
#: For consumers of the sensor streams (joint states, chamber pressures, IMUs): SensorDataQoS.
SENSOR_CONSUMER_QOS = qos_profile_sensor_data
