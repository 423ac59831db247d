# ROS 2 parameters of the OSOR nodes (ros__parameters format; `osor up --params` takes another file).
# Sections are node names (each node runs under the graph's namespace, /osor by default). Every
# parameter is declared with a description and range in its node (README "Parameters"); `osor up`
# checks this file before anything starts: an unknown node or parameter is an error.
driver:
  ros__parameters:
    baudrate: 2000000              # UART baud rate; ignored by the pty and USB CDC
    # Per-chamber gauge limits in chamber order (pinky, ring, left palm, middle, index, thumb, right
    # palm; proximal before distal): the paper's test range, -50..140 kPa (Sec. V-B). Changeable at
    # run time within the controller's own limits.
    min_pressure_kpa: [-50.0, -50.0, -50.0, -50.0, -50.0, -50.0, -50.0, -50.0, -50.0, -50.0, -50.0, -50.0]
    max_pressure_kpa: [140.0, 140.0, 140.0, 140.0, 140.0, 140.0, 140.0, 140.0, 140.0, 140.0, 140.0, 140.0]
    slew_kpa_per_s: 1000.0         # fastest setpoint change per chamber (run-time changeable)
    start_enabled: true            # false: refuse commands until /osor/enable is called with true
    joint_frames_file: ""           # frames fitted by `osor calibrate`; empty: kinematics.yaml
    publish_orientations: false    # true: fused orientations in every Imu message (relative heading)
    absent_imus: ""                # IMUs not fitted, comma separated (a scene sets these): never fused or published
    joint_state_rate_hz: 200.0     # decimated from the telemetry rate (1 kHz on the simulated hand)
    pressure_rate_hz: 100.0
    imu_rate_hz: 50.0              # per IMU, 13 topics; 0 publishes none
    diagnostics_rate_hz: 1.0
    idle_telemetry_rate_hz: 10     # telemetry asked of the controller while the hand is at rest (0: full rate);
    idle_after_s: 0.5              # ... after this long at rest; any command or motion: full rate at once
    heartbeat_period_s: 0.1        # the controller vents after watchdog_timeout_s (config/sim.yaml: 0.5 s)
    handshake_timeout_s: 2.0
    vent_timeout_s: 5.0            # the simulated lines vent from -50 kPa in about 0.1 s
    stale_after_s: 0.1             # telemetry this late (at rest: past the idle period): outputs stale (diagnostics)
    link_timeout_s: 1.0            # no telemetry this long: link lost, vent attempt, reconnect
    max_frame_lag_s: 0.05          # frames older than the freshest by this much are not published
    tracking_fault_kpa: 15.0       # a chamber this far from a steady setpoint ...
    tracking_fault_s: 1.0          # ... this long without getting closer is a hardware fault: vent, latch the e-stop
    estimator:                     # the hinge filter (README: "Joint-angle estimator")
      gyro_noise_rad_s: 0.005        # tell it the IMUs' noise (here: the simulated hand's, sim.yaml)
      accel_noise_m_s2: 0.05
      bias_drift_rad_s_per_sqrt_s: 0.0002
      initial_bias_std_rad_s: 0.03   # sqrt(2) x the gyros' zero-rate offset (1 sigma per axis); wider than the simulated hand's
      initial_angle_std_rad: 2.0
      dynamic_noise_gain: 1.0
      gate_sigma: 5.0
      reacquire_after_s: 0.25
      gyro_hold_s: 0.1
      coast_time_s: 0.2
      joint_accel_std_rad_s2: 50.0
      max_joint_rate_rad_s: 10.0
      gravity_every: 2
      accel_bias_std_m_s2: 0.0           # > 0 learns accelerometer biases: for a palm that turns (docs/estimator.md) ...
      accel_bias_drift_m_s2_per_sqrt_s: 0.0001
      still_rate_rad_s: 0.05             # ... while a joint and those it hangs from turn slower than this
      mounting_std_rad: 0.0              # > 0 learns each chip's hinge-axis tilt from the gyros (docs/estimator.md)
gestures:
  ros__parameters:
    transition_time_s: 0.6
    command_rate_hz: 50.0
    closed_loop: true              # trim pressures from the measured joint angles (false: the model's plan alone)
    tolerance_deg: 1.5             # a move has settled once every targeted joint is this close and still
    settle_timeout_s: 3.0          # ... or this long after its transition: answered "not reached"
demo:
  ros__parameters:
    hold_time_s: 0.5               # after the gesture's answer (which comes once it has settled)
    retry_time_s: 10.0
    answer_timeout_s: 30.0         # unanswered this long: sent once more (a starting graph can lose an answer)
recorder:
  ros__parameters:
    compression: zstd
