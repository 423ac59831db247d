"""osor_driver: the valve-controller driver.

``core`` is the driver's logic as a synchronous step, with ``guard`` (hardware faults), ``freshness``
(late frames), ``imu_health`` (which IMUs and joints to trust) and ``commands`` (validation, slew)
as its pure parts; ``link`` is the serial port; ``runner`` the read thread around the core;
``realtime`` every real-time measure; ``parameters`` the node's parameter table. None of these
imports rclpy: ``node`` is the thin ROS 2 shell.
"""
