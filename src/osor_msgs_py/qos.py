"""QoS profiles of the OSOR topics (the one module of the contract that imports rclpy).

Everything is RELIABLE and VOLATILE so that ``ros2 topic echo``, ``ros2 bag record`` and a plain
``create_subscription(..., 10)`` all match without flags; depth bounds the queue so a slow
subscriber never grows memory. The setpoints topic is TRANSIENT_LOCAL so a late joiner sees
what the hand is currently commanded to do.

Publishers and consumers follow REP 2003: a driver offers its sensor streams reliable, and their
consumers subscribe best effort (``SENSOR_CONSUMER_QOS``), which a reliable publisher serves too.
A reliable subscriber costs the driver a wake-up of Fast DDS's event thread per message and a
stream of acknowledgements: about 5 points of a core with every stream subscribed at the default
rates, where the driver shares its cores (docs/BENCHMARKS.md).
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
