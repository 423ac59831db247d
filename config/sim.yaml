# The simulated hand: valve-controller firmware, pneumatics, actuators and IMUs (src/osor_sim).
# The actuators themselves are the AOB model of config/actuators.yaml.
seed: 1                         # one seed drives every random draw; same seed, same run
telemetry_rate_hz: 1000         # telemetry frames per second (and physics steps)
ticks_per_wake: 4               # ticks computed together per wake-up (IMUs and telemetry in one batch,
                                # far cheaper than one at a time: docs/BENCHMARKS.md), each frame still
                                # written at its own time; host messages take effect up to this many
                                # periods later
status_rate_hz: 10              # STATUS frames per second
firmware_version: 1
watchdog_timeout_s: 0.5         # no host message for this long: vent everything, latch the fault

pressure_limits_kpa: [-50.0, 140.0]   # gauge; the firmware clamps setpoints to these (paper Sec. V-B)
regulation_deadband_kpa: 1.0    # bang-bang regulation: fill below setpoint - band, exhaust above + band

pneumatics:                     # isothermal chambers, ISO 6358 flow through each channel's two valves
  atmosphere_kpa: 101.325
  supply_pressure_kpa: 200.0    # pressure pump line, behind every fill valve (gauge)
  vacuum_pressure_kpa: -70.0    # vacuum pump line, behind every exhaust valve (gauge)
  fill_conductance_l_per_s_bar: 0.007      # sonic conductance C of the smallest line's fill valve
  exhaust_conductance_l_per_s_bar: 0.007   # ... and exhaust valve; each line's valves are sized to its
                                           # volume at rest, so every line has the same time constant
  critical_pressure_ratio: 0.3  # b: flow is choked below this downstream/upstream ratio
  tubing_volume_ml: 2.0         # dead volume of each line (tube and palm channel)

pressure_sensor:
  noise_kpa: 0.1                # 1 sigma
  resolution_kpa: 0.05          # ADC step; telemetry then carries 10 Pa units

mechanics:
  time_constant_s: 0.05         # first-order lag of each joint toward its quasi-static angle

manufacturing_spread:           # each simulated hand is one seeded "print" of the nominal design
  modulus_relative_std: 0.03    # per chamber, on the effective modulus
  rest_angle_std_deg: 1.0       # per joint (paper: unloaded fingers at 88-93 deg)

imu:
  accel_range_g: 16             # full scale: 2, 4, 8 or 16 g
  gyro_range_dps: 2000          # full scale: 250, 500, 1000 or 2000 deg/s
  accel_noise_m_s2: 0.05        # white noise per sample (1 sigma per axis)
  gyro_noise_rad_s: 0.005
  gyro_bias_std_rad_s: 0.005    # constant per-axis bias drawn once per IMU (0.3 deg/s)
  gyro_bias_drift_std_rad_s: 0.001   # slowly drifting part of the bias (1 sigma) ...
  gyro_bias_drift_time_s: 300.0      # ... and its correlation time
  accel_bias_std_m_s2: 0.02     # constant per-axis accelerometer bias (2 mg)
  mounting_error_std_deg: 0.0   # chips sit this far (per axis) from kinematics.yaml's mounting
  drop_probability: 0.0         # each IMU sample is lost (flagged invalid) with this probability
  timestamp_jitter_us: 0.0      # 1 sigma of each frame's timestamp around its true sampling time
  quaternion_imus: []           # IMUs (names) that fuse on board and send orientation quaternions
  absent_imus: []               # IMUs (names) not fitted: never sampled, flagged invalid (a scene sets these)

contact:                        # rigid objects fixed in front of the hand (a scene sets them); the
                                # segments' thickness is kinematics.yaml's segment_radius_mm
  objects: []                   # each: name, shape (sphere | cylinder | box), diameter_mm (sphere,
                                # cylinder), length_mm (cylinder, along its z), size_mm (box: x y z),
                                # position_mm and yaw_pitch_roll_deg (palm base frame), mass_kg, friction,
                                # placed_when_clear (true: put there once no segment overlaps it)

mounting_yaw_pitch_roll_deg: [0.0, 0.0, 0.0]  # world from palm base (intrinsic z-y'-x''): palm down,
                                # back of the hand up; [0, 90, 0] hangs the hand fingers down. Gravity
                                # (world -z) reaches the IMUs and the held check; the driver needs none

wrist_motion:                   # the palm base turning and moving (gravity changes direction)
  enabled: false
  yaw_amplitude_deg: 60.0
  pitch_amplitude_deg: 70.0
  roll_amplitude_deg: 95.0      # beyond 90: finger hinges turn vertical now and then
  translation_amplitude_mm: 50.0

faults:                         # fault injection for testing (all off); times in simulated seconds
  drop_byte_probability: 0.0    # each sent byte is lost with this probability
  corrupt_byte_probability: 0.0 # each sent byte gets a bit flipped with this probability
  latency_spike_probability: 0.0  # per tick, the output stalls for latency_spike_s
  latency_spike_s: 0.0
  stuck_valve_channel: null     # a channel (0-11) whose stuck_valve is stuck open (stuck_open) or closed
  stuck_valve: fill             # fill or exhaust
  stuck_open: true
  leak_channel: null            # a channel (0-11) leaking to atmosphere ...
  leak_conductance_l_per_s_bar: 0.0   # ... through this sonic conductance
  imu_stop: null                # an IMU (0-12) whose samples turn invalid at imu_fault_at_s
  imu_garbage: null             # an IMU (0-12) sending random counts, flagged valid, from imu_fault_at_s
  imu_frozen: null              # an IMU (0-12) repeating its last sample, flagged valid, from imu_fault_at_s
  imu_fault_at_s: 0.0
  controller_reset_at_s: null   # the controller reboots (loses its session) at this time
  port_loss_at_s: null          # the serial device disappears at this time ...
  port_loss_s: 1.0              # ... for this long (use osor sim --link so it returns at the same path)
