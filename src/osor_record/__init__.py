"""osor_record: recording ROS 2 topics to MCAP files in the ROS 2 profile, and reading them back.

``msgdefs`` builds ``ros2msg`` schemas from the ``.msg`` files the ROS wheels ship, ``writer``
writes MCAP as rosbag2 does, ``summary`` describes a recording; only ``node`` imports rclpy.
"""
