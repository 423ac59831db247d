"""The driver node's parameters (README: "Parameters"), and the settings they make.

Pure: ``osor up`` checks a configuration against this table before anything starts, and the node
declares exactly these. Units are in the names; the settings are SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from osor_config import ConfigError
from osor_config.parameters import ParameterSpec, Value, name_indices
from osor_estimator import EstimatorSettings
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, IMU_NAMES, NUM_CHAMBERS

from .commands import CommandError, PressureLimits
from .core import DriverSettings
from .guard import GuardSettings

PRESSURE_RANGE_KPA = (-100.0, 300.0)
_DEFAULTS = DriverSettings()
_ESTIMATOR = EstimatorSettings()

#: The estimator's settings as ``estimator.<name>``: description and range.
ESTIMATOR_PARAMETERS: tuple[ParameterSpec, ...] = tuple(
    ParameterSpec(f"estimator.{name}", getattr(_ESTIMATOR, name), description, low, high)
    for name, description, low, high in (
        ("gyro_noise_rad_s", "per-sample gyro noise, 1 sigma per axis (rad/s)", 1e-5, 1.0),
        ("accel_noise_m_s2", "per-sample accelerometer noise, 1 sigma per axis (m/s^2)", 1e-4, 10.0),
        ("bias_drift_rad_s_per_sqrt_s", "random walk allowed for each joint-rate bias (rad/s/sqrt(s))", 0.0, 0.1),
        ("initial_bias_std_rad_s", "prior on each joint-rate bias (rad/s); 0 = no bias estimation", 0.0, 1.0),
        ("initial_angle_std_rad", "prior on each angle before gravity has shown it (rad)", 0.01, 10.0),
        ("dynamic_noise_gain", "weight of the two IMUs' disagreement in the angle noise; 0 = off", 0.0, 100.0),
        ("gate_sigma", "angle measurements beyond this many sigma are rejected", 1.0, 100.0),
        ("reacquire_after_s", "this long rejecting every measurement resets a joint's angle prior (s)", 0.01, 60.0),
        ("gyro_hold_s", "a parent IMU's missing gyro samples are its last one for this long (s)", 0.0, 1.0),
        ("coast_time_s", "while a joint's rate is unknown, its last rate is kept, fading (s)", 1e-4, 10.0),
        ("joint_accel_std_rad_s2", "meanwhile its uncertainty grows at this joint acceleration (rad/s^2)", 0.0, 1e5),
        ("max_joint_rate_rad_s", "up to this joint rate (rad/s)", 0.0, 1000.0),
        ("gravity_every", "fuse the angle measurement on every n-th sample at most", 1, 100),
        ("accel_bias_std_m_s2", "prior on each accelerometer bias in a hinge plane (m/s^2); 0 = none", 0.0, 10.0),
        ("accel_bias_drift_m_s2_per_sqrt_s", "random walk of each accelerometer bias (m/s^2/sqrt(s))", 0.0, 1.0),
        ("still_rate_rad_s", "biases are learnt while a joint's chain turns slower than this (rad/s)", 0.0, 100.0),
        ("mounting_std_rad", "prior on each chip's hinge-axis tilt (rad); 0 = the configured axes", 0.0, 0.5),
    )
)

DRIVER_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("port", "", "pyserial URL of the valve controller (pty path, /dev/ttyUSB0, loop://)"),
    ParameterSpec("baudrate", 2_000_000, "UART baud rate (ignored by pty and USB CDC)", 9600, 12_000_000),
    ParameterSpec(
        "min_pressure_kpa",
        (DEFAULT_MIN_PRESSURE_PA / 1e3,) * NUM_CHAMBERS,
        "lowest gauge pressure per chamber, chamber order (kPa)",
        *PRESSURE_RANGE_KPA,
        length=NUM_CHAMBERS,
        read_only=False,
    ),
    ParameterSpec(
        "max_pressure_kpa",
        (DEFAULT_MAX_PRESSURE_PA / 1e3,) * NUM_CHAMBERS,
        "highest gauge pressure per chamber, chamber order (kPa)",
        *PRESSURE_RANGE_KPA,
        length=NUM_CHAMBERS,
        read_only=False,
    ),
    ParameterSpec("slew_kpa_per_s", 1000.0, "fastest setpoint change per chamber (kPa/s)", 1.0, 1e5, read_only=False),
    ParameterSpec("start_enabled", True, "accept commands from the start (false: only after the enable service)"),
    ParameterSpec("joint_frames_file", "", "joint frames fitted by osor calibrate (empty: from kinematics.yaml)"),
    ParameterSpec("publish_orientations", False, "fill each Imu message's orientation (palm attitude + joint angles)"),
    ParameterSpec(
        "absent_imus", "", "IMUs not fitted (comma-separated names): not fused or published; their joints unknown"
    ),
    ParameterSpec(
        "joint_state_rate_hz", 200.0, "JointState rate, decimated from telemetry (Hz)", 1.0, 2000.0, read_only=False
    ),
    ParameterSpec(
        "pressure_rate_hz",
        100.0,
        "chamber pressure rate, decimated from telemetry; 0 = none (Hz)",
        0.0,
        2000.0,
        read_only=False,
    ),
    ParameterSpec("imu_rate_hz", 50.0, "per-IMU sensor_msgs/Imu rate; 0 publishes none (Hz)", 0.0, 2000.0),
    ParameterSpec("diagnostics_rate_hz", 1.0, "rate of /diagnostics (Hz)", 0.1, 10.0),
    ParameterSpec(
        "idle_telemetry_rate_hz",
        _DEFAULTS.idle_telemetry_rate_hz,
        "telemetry rate asked of the controller while the hand is at rest; 0 = the full rate always (Hz)",
        0,
        65535,
    ),
    ParameterSpec(
        "idle_after_s", _DEFAULTS.idle_after_s, "... once the hand has been at rest this long (s)", 0.0, 60.0
    ),
    ParameterSpec(
        "heartbeat_period_s",
        _DEFAULTS.heartbeat_period_s,
        "heartbeat period; at most half the controller watchdog timeout (checked at connect) (s)",
        0.01,
        1.0,
    ),
    ParameterSpec("handshake_timeout_s", _DEFAULTS.handshake_timeout_s, "time allowed for HELLO_ACK (s)", 0.1, 30.0),
    ParameterSpec("vent_timeout_s", _DEFAULTS.vent_timeout_s, "time allowed for venting on shutdown (s)", 0.0, 30.0),
    ParameterSpec(
        "stale_after_s",
        _DEFAULTS.stale_after_s,
        "telemetry this late marks the outputs stale; a hand at rest's frames are due an idle period apart (s)",
        0.005,
        10.0,
    ),
    ParameterSpec("link_timeout_s", _DEFAULTS.link_timeout_s, "no telemetry for this long: reconnect (s)", 0.05, 60.0),
    ParameterSpec(
        "max_frame_lag_s",
        _DEFAULTS.max_frame_lag_s,
        "frames this much older than the freshest are not published (s)",
        0.001,
        10.0,
    ),
    ParameterSpec(
        "tracking_fault_kpa",
        GuardSettings().tracking_fault_pa / 1e3,
        "a chamber this far from a steady setpoint ... (kPa)",
        1.0,
        300.0,
    ),
    ParameterSpec(
        "tracking_fault_s",
        GuardSettings().tracking_fault_s,
        "... for this long without getting closer is a hardware fault: vent, latch (s)",
        0.05,
        60.0,
    ),
    *ESTIMATOR_PARAMETERS,
)


def limits_from_kpa(min_kpa: tuple[float, ...], max_kpa: tuple[float, ...]) -> PressureLimits:
    """Per-chamber limits from kPa values; ConfigError naming the chamber if one is inverted."""
    try:
        return PressureLimits([v * 1e3 for v in min_kpa], [v * 1e3 for v in max_kpa])
    except CommandError as error:
        raise ConfigError(f"min_pressure_kpa / max_pressure_kpa: {error}") from None


def settings_from_parameters(values: Mapping[str, Value]) -> DriverSettings:
    """DriverSettings from a complete set of checked parameter values (``with_defaults``)."""
    idle_hz, link_timeout_s = values["idle_telemetry_rate_hz"], values["link_timeout_s"]
    if idle_hz and idle_hz * link_timeout_s < 2:
        raise ConfigError(
            f"idle_telemetry_rate_hz {idle_hz} would leave more than half of link_timeout_s ({link_timeout_s} s) "
            f"between frames of a hand at rest: at least {math.ceil(2 / link_timeout_s)} Hz, or 0"
        )
    return DriverSettings(
        heartbeat_period_s=values["heartbeat_period_s"],
        handshake_timeout_s=values["handshake_timeout_s"],
        vent_timeout_s=values["vent_timeout_s"],
        stale_after_s=values["stale_after_s"],
        link_timeout_s=values["link_timeout_s"],
        max_frame_lag_s=values["max_frame_lag_s"],
        idle_telemetry_rate_hz=idle_hz,
        idle_after_s=values["idle_after_s"],
        slew_pa_per_s=values["slew_kpa_per_s"] * 1e3,
        start_enabled=values["start_enabled"],
        limits=limits_from_kpa(values["min_pressure_kpa"], values["max_pressure_kpa"]),
        guard=GuardSettings(values["tracking_fault_kpa"] * 1e3, values["tracking_fault_s"]),
        estimator=EstimatorSettings(
            **{spec.name.removeprefix("estimator."): values[spec.name] for spec in ESTIMATOR_PARAMETERS}
        ),
        fuse_orientations=values["publish_orientations"],
        absent_imus=name_indices(values["absent_imus"], IMU_NAMES, "absent_imus", "IMU"),
    )
