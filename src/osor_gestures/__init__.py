"""osor_gestures: named hand gestures as joint-angle targets, planned into 12 chamber pressures.

``library`` reads and validates ``config/gestures.yaml``, ``planner`` turns targets into pressures
through the actuator response and ramps between them; ``node`` is the ROS 2 shell (one Trigger
service per gesture). Only ``node`` imports rclpy.
"""
