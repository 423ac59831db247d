"""Settings of the simulated hand, read from ``config/sim.yaml``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from osor_actuator.model_config import ManufacturingSpread
from osor_config import ConfigNode, load_config
from osor_config.scenes import Scene
from osor_msgs_py.layout import IMU_NAMES

from .faults import LITRE_PER_S_BAR, FaultSettings, load_faults
from .imu import ImuSettings
from .objects import SceneObject, load_objects
from .wrist import WristMotionSettings


@dataclass(frozen=True)
class PneumaticSettings:
    atmosphere_pa: float = 101_325.0
    supply_pressure_pa: float = 200_000.0  # gauge
    vacuum_pressure_pa: float = -70_000.0  # gauge
    fill_conductance: float = 7e-11  # m^3/(s Pa), ISO 6358 sonic conductance of the smallest line's valves
    exhaust_conductance: float = 7e-11  # (each line's are sized to its volume: osor_sim.plant)
    critical_pressure_ratio: float = 0.3
    tubing_volume_m3: float = 2e-6


@dataclass(frozen=True)
class SimSettings:
    seed: int = 1
    telemetry_rate_hz: int = 1000
    ticks_per_wake: int = 1  # ticks computed per wake-up of the pty server (each written at its time)
    status_rate_hz: int = 10
    firmware_version: int = 1
    watchdog_timeout_s: float = 0.5
    min_pressure_pa: float = -50_000.0
    max_pressure_pa: float = 140_000.0
    regulation_deadband_pa: float = 1_000.0
    pneumatics: PneumaticSettings = PneumaticSettings()
    pressure_noise_pa: float = 100.0
    pressure_resolution_pa: float = 50.0
    mechanical_time_constant_s: float = 0.05
    spread: ManufacturingSpread = field(default_factory=ManufacturingSpread)
    imu: ImuSettings = field(default_factory=ImuSettings)
    wrist: WristMotionSettings = field(default_factory=WristMotionSettings)
    faults: FaultSettings = field(default_factory=FaultSettings)
    objects: tuple[SceneObject, ...] = ()  # rigid, fixed in the palm base frame (osor_sim.contact)
    # World from palm base, intrinsic yaw-pitch-roll (z-y'-x''): (0, 0, 0) is palm down, gravity -z.
    mounting_yaw_pitch_roll_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)


def config_int(node: ConfigNode, key: str, choices: tuple[int, ...]) -> int:
    """An integer that must be one of ``choices`` (IMU full-scale settings are discrete)."""
    value = node.integer(key)
    if value not in choices:
        raise node.error(key, f"{value} is not one of {choices}")
    return value


def _pneumatics(node: ConfigNode, max_kpa: float, min_kpa: float) -> PneumaticSettings:
    return PneumaticSettings(
        atmosphere_pa=node.number("atmosphere_kpa", low=50.0, high=120.0) * 1e3,
        supply_pressure_pa=node.number("supply_pressure_kpa", low=max_kpa, high=1000.0) * 1e3,
        vacuum_pressure_pa=node.number("vacuum_pressure_kpa", low=-101.0, high=min_kpa) * 1e3,
        fill_conductance=node.number("fill_conductance_l_per_s_bar", low=1e-6, high=100.0) * LITRE_PER_S_BAR,
        exhaust_conductance=node.number("exhaust_conductance_l_per_s_bar", low=1e-6, high=100.0) * LITRE_PER_S_BAR,
        critical_pressure_ratio=node.number("critical_pressure_ratio", low=0.0, high=0.99),
        tubing_volume_m3=node.number("tubing_volume_ml", low=0.0, high=1000.0) * 1e-6,
    )


def _imu(node: ConfigNode) -> ImuSettings:
    return ImuSettings(
        accel_range_g=config_int(node, "accel_range_g", (2, 4, 8, 16)),
        gyro_range_dps=config_int(node, "gyro_range_dps", (250, 500, 1000, 2000)),
        accel_noise_m_s2=node.number("accel_noise_m_s2", low=0.0, high=10.0),
        gyro_noise_rad_s=node.number("gyro_noise_rad_s", low=0.0, high=1.0),
        gyro_bias_std_rad_s=node.number("gyro_bias_std_rad_s", low=0.0, high=1.0),
        gyro_bias_drift_std_rad_s=node.number("gyro_bias_drift_std_rad_s", low=0.0, high=1.0),
        gyro_bias_drift_time_s=node.number("gyro_bias_drift_time_s", low=1.0, high=1e6),
        accel_bias_std_m_s2=node.number("accel_bias_std_m_s2", low=0.0, high=2.0),
        mounting_error_std_rad=float(np.deg2rad(node.number("mounting_error_std_deg", low=0.0, high=20.0))),
        drop_probability=node.number("drop_probability", low=0.0, high=1.0),
        timestamp_jitter_s=node.number("timestamp_jitter_us", low=0.0, high=1e5) * 1e-6,
        quaternion_imus=_imu_indices(node, "quaternion_imus"),
        absent_imus=_imu_indices(node, "absent_imus"),
    )


def _imu_indices(node: ConfigNode, key: str) -> tuple[int, ...]:
    names = node.raw(key)
    if not isinstance(names, list) or not all(isinstance(name, str) for name in names):
        raise node.error(key, f"expected a list of IMU names, got {names!r}")
    unknown = [name for name in names if name not in IMU_NAMES]
    if unknown:
        raise node.error(key, f"unknown IMU {unknown[0]!r}; valid: {', '.join(IMU_NAMES)}")
    return tuple(IMU_NAMES.index(name) for name in names)


def _wrist(node: ConfigNode) -> WristMotionSettings:
    return WristMotionSettings(
        enabled=node.boolean("enabled"),
        yaw_amplitude_rad=float(np.deg2rad(node.number("yaw_amplitude_deg", low=0.0, high=180.0))),
        pitch_amplitude_rad=float(np.deg2rad(node.number("pitch_amplitude_deg", low=0.0, high=180.0))),
        roll_amplitude_rad=float(np.deg2rad(node.number("roll_amplitude_deg", low=0.0, high=180.0))),
        translation_amplitude_m=node.number("translation_amplitude_mm", low=0.0, high=1000.0) * 1e-3,
    )


def load_sim_settings(directory: Path | None = None, scene: Scene | None = None) -> SimSettings:
    """Settings from ``sim.yaml``, with a scene's absent IMUs and overrides on top; every value is
    range-checked and errors name the key (and the scene)."""
    config = load_config("sim.yaml", directory)
    if scene is not None:
        config = config.overridden(scene.sim_overrides, f"scene {scene.name}")
    imu, sensor, spread = config.node("imu"), config.node("pressure_sensor"), config.node("manufacturing_spread")
    limits = config.numbers("pressure_limits_kpa", length=2)
    if not limits[0] < 0.0 < limits[1]:
        raise config.error("pressure_limits_kpa", f"need min < 0 < max, got {limits}")
    settings = SimSettings(
        seed=config.integer("seed", low=0),
        telemetry_rate_hz=config.integer("telemetry_rate_hz", low=50, high=2000),
        ticks_per_wake=config.integer("ticks_per_wake", low=1, high=20),
        status_rate_hz=config.integer("status_rate_hz", low=1, high=100),
        firmware_version=config.integer("firmware_version", low=0, high=65535),
        watchdog_timeout_s=config.number("watchdog_timeout_s", low=0.05, high=60.0),
        min_pressure_pa=limits[0] * 1e3,
        max_pressure_pa=limits[1] * 1e3,
        regulation_deadband_pa=config.number("regulation_deadband_kpa", low=0.0, high=20.0) * 1e3,
        pneumatics=_pneumatics(config.node("pneumatics"), limits[1], limits[0]),
        pressure_noise_pa=sensor.number("noise_kpa", low=0.0, high=10.0) * 1e3,
        pressure_resolution_pa=sensor.number("resolution_kpa", low=0.0, high=10.0) * 1e3,
        mechanical_time_constant_s=config.node("mechanics").number("time_constant_s", low=1e-3, high=5.0),
        spread=ManufacturingSpread(
            modulus_relative_std=spread.number("modulus_relative_std", low=0.0, high=0.3),
            rest_angle_std_rad=float(np.deg2rad(spread.number("rest_angle_std_deg", low=0.0, high=10.0))),
        ),
        imu=_imu(imu),
        wrist=_wrist(config.node("wrist_motion")),
        faults=load_faults(config.node("faults")),
        objects=load_objects(config.node("contact")),
        mounting_yaw_pitch_roll_rad=tuple(np.deg2rad(config.numbers("mounting_yaw_pitch_roll_deg", length=3)).tolist()),
    )
    config.check_unknown_keys()
    if settings.status_rate_hz > settings.telemetry_rate_hz:
        raise config.error("status_rate_hz", "must not exceed telemetry_rate_hz")
    return settings
