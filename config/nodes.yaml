# ROS 2 parameters of the OSOR nodes (ros__parameters format; `osor up --params` takes another file).
# Each parameter is declared with a description and range in its node; see README "Parameters".
osor_driver:
  ros__parameters:
    baudrate: 2000000              # UART baud rate; ignored by the pty and USB CDC
    min_pressure_kpa: -50.0        # gauge; the paper's test range (Sec. V-B)
    max_pressure_kpa: 140.0
    joint_state_rate_hz: 200.0     # decimated from the telemetry rate (1 kHz on the simulated hand)
    pressure_rate_hz: 100.0
    imu_rate_hz: 50.0              # per IMU, 13 topics; 0 publishes none
    diagnostics_rate_hz: 1.0
    heartbeat_period_s: 0.1        # the controller vents after watchdog_timeout_s (config/sim.yaml: 0.5 s)
    handshake_timeout_s: 2.0
    vent_timeout_s: 2.0
    estimator:
      correction_gain_per_s: 2.0
      accel_rejection_m_s2: 2.0
      min_gravity_visibility: 0.25
osor_gestures:
  ros__parameters:
    transition_time_s: 0.6
    command_rate_hz: 50.0
osor_demo:
  ros__parameters:
    hold_time_s: 1.2
osor_recorder:
  ros__parameters:
    compression: zstd
