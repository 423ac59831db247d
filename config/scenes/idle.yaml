# A hand that waits: every IMU fitted and fused, joint states and pressures published, no IMU topics,
# and idle telemetry as soon as the hand is still.
description: the hand waiting for a command, watched through joint states and pressures only
driver:
  imu_rate_hz: 0
  idle_after_s: 0.2
