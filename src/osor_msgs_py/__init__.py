"""osor_msgs_py: the interface contract of the OSOR hand software.

``layout`` (joints, chambers, IMUs, regions, limits) and ``names`` (topics, services) are pure
Python; ``qos`` imports rclpy and ``convert`` imports the standard message packages, so import
those submodules explicitly where ROS is available.
"""
