"""osor_protocol: serial protocol v1 between the host and the OSOR valve controller.

Pure Python (struct, binascii, numpy); no ROS. See docs/protocol.md for the wire format.
"""
