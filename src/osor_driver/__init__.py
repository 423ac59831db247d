"""osor_driver: the valve-controller driver.

``link`` (serial session), ``commands`` (validation) and
``driver`` (the read loop tying them together) are plain Python and import no rclpy; ``node`` is
the thin ROS 2 shell.
"""
