"""osor_ros: small helpers shared by the ROS 2 shells of the OSOR nodes (parameters, context)."""
