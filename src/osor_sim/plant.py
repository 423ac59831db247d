"""Physics of the simulated hand: chamber pneumatics, joint motion and IMU samples.

Pneumatics: each chamber is filled through its fill valve from the pressure pump and emptied
through its exhaust valve into the vacuum line, with orifice flow ``dp/dt = c * sqrt(drop)``.
Mechanics: each joint follows its quasi-static angle (osor_actuator) with a first-order lag.
IMUs: specific force (gravity seen by the segment) and angular rate from the segment tree
(osor_kinematics), plus white noise and a constant per-IMU gyro bias, quantised to int16 counts
by the protocol's TelemetryScale. All random draws come from one seeded Generator.
"""

from __future__ import annotations

import numpy as np

from osor_actuator import ActuatorResponse
from osor_kinematics import HandKinematics
from osor_kinematics.hand import GRAVITY_WORLD_M_S2
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_IMUS

from .settings import SimSettings


class HandPlant:
    """State and dynamics of the 12 chambers, 12 joints and 13 IMUs."""

    def __init__(
        self,
        settings: SimSettings,
        response: ActuatorResponse,
        kinematics: HandKinematics,
        rng: np.random.Generator,
    ) -> None:
        self.settings = settings
        self.response = response
        self.kinematics = kinematics
        self.rng = rng
        self.pressure_pa = np.zeros(NUM_CHAMBERS)
        self.angle_rad = response.angle_rad(self.pressure_pa)
        self.velocity_rad_s = np.zeros(NUM_CHAMBERS)
        self.gyro_bias_rad_s = rng.normal(0.0, settings.imu.gyro_bias_std_rad_s, (NUM_IMUS, 3))

    def step(self, dt_s: float, fill_open: np.ndarray, exhaust_open: np.ndarray) -> None:
        """Advance pneumatics and joints by ``dt_s`` with the given valve states."""
        s = self.settings
        supply_drop = np.maximum(s.supply_pressure_pa - self.pressure_pa, 0.0)
        exhaust_drop = np.maximum(self.pressure_pa - s.vacuum_pressure_pa, 0.0)
        rate = fill_open * s.fill_coefficient * np.sqrt(supply_drop)
        rate -= exhaust_open * s.exhaust_coefficient * np.sqrt(exhaust_drop)
        # Never step past the line pressure the valve connects to.
        self.pressure_pa = np.clip(self.pressure_pa + rate * dt_s, s.vacuum_pressure_pa, s.supply_pressure_pa)
        target = self.response.angle_rad(self.pressure_pa)
        blend = 1.0 - np.exp(-dt_s / s.mechanical_time_constant_s)
        previous = self.angle_rad
        self.angle_rad = previous + blend * (target - previous)
        self.velocity_rad_s = (self.angle_rad - previous) / dt_s

    def measured_pressure_pa(self) -> np.ndarray:
        """What the controller's pressure sensors read now."""
        return self.pressure_pa + self.rng.normal(0.0, self.settings.pressure_noise_pa, NUM_CHAMBERS)

    def imu_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """(specific force m/s^2, angular rate rad/s), each (13, 3), in each IMU's frame."""
        imu = self.settings.imu
        world_from_segment = self.kinematics.segment_orientations(self.angle_rad)
        specific_force = np.einsum("nji,j->ni", world_from_segment, -GRAVITY_WORLD_M_S2)
        omega = self.kinematics.segment_angular_velocities(self.angle_rad, self.velocity_rad_s)
        noise = self.rng.normal(0.0, 1.0, (2, NUM_IMUS, 3))
        accel = specific_force + imu.accel_noise_m_s2 * noise[0]
        gyro = omega + self.gyro_bias_rad_s + imu.gyro_noise_rad_s * noise[1]
        return accel, gyro
