# The simulated hand: valve-controller firmware, pneumatics and IMUs (src/osor_sim).
seed: 1                         # one seed drives every random draw; same seed, same run
telemetry_rate_hz: 1000         # telemetry frames per second (and physics steps)
status_rate_hz: 10              # STATUS frames per second
firmware_version: 1
watchdog_timeout_s: 0.5         # no host message for this long: vent everything, latch the fault

pressure_limits_kpa: [-50.0, 140.0]   # gauge; the firmware clamps setpoints to these (paper Sec. V-B)
regulation_deadband_kpa: 1.0    # bang-bang regulation: fill below setpoint - band, exhaust above + band
supply_pressure_kpa: 200.0      # pressure pump line (gauge)
vacuum_pressure_kpa: -70.0      # vacuum pump line, behind every exhaust valve (gauge)
fill_coefficient_pa_sqrt_per_s: 1000.0     # dp/dt = c * sqrt(pressure drop across the open valve)
exhaust_coefficient_pa_sqrt_per_s: 1000.0
pressure_noise_kpa: 0.1         # pressure sensor noise (1 sigma); telemetry quantises to 10 Pa
mechanical_time_constant_s: 0.05   # first-order lag of each joint toward its quasi-static angle

imu:
  accel_range_g: 16             # full scale: 2, 4, 8 or 16 g
  gyro_range_dps: 2000          # full scale: 250, 500, 1000 or 2000 deg/s
  accel_noise_m_s2: 0.05        # white noise per sample (1 sigma)
  gyro_noise_rad_s: 0.005
  gyro_bias_std_rad_s: 0.002    # constant per-axis bias drawn once per IMU
