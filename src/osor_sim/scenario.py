"""Offline IMU scenarios: a whole run of true joint motion and raw samples, generated in chunks.

Used by the estimator's tests and benchmark (the live simulator samples the same ``ImuBank`` a
few ticks at a time). Joints move between random targets inside their reach, through a rate limit and
two first-order lags, so the motion is as fast as a pneumatic finger's and its accelerations stay
bounded; the wrist moves as ``WristMotion``; sample times jitter; samples may drop. Seeded: the
same settings give the same run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from osor_actuator import HandModel
from osor_kinematics import HandKinematics
from osor_kinematics.hand import STANDARD_GRAVITY_M_S2
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, NUM_IMUS, NUM_JOINTS
from osor_protocol.messages import TelemetryScale

from .imu import ImuBank, ImuSettings, PointAccelerations
from .wrist import WristMotion, WristMotionSettings

G = STANDARD_GRAVITY_M_S2  # m/s^2 per g, for the specifications below


@dataclass(frozen=True)
class JointMotionSettings:
    hold_s: tuple[float, float] = (0.2, 1.5)  # each joint holds a target this long (uniform)
    max_speed_rad_s: float = 8.0  # rate limit toward the target (pneumatic fill/vent rate)
    time_constants_s: tuple[float, float] = (0.06, 0.04)  # the two smoothing lags


#: The benchmark's scenario: its sensor errors, wrist motion that turns hinges vertical.
BENCHMARK_IMU = ImuSettings(
    accel_noise_m_s2=0.02 * G,
    gyro_noise_rad_s=np.deg2rad(0.3),
    gyro_bias_std_rad_s=np.deg2rad(0.5),
    gyro_bias_drift_std_rad_s=np.deg2rad(0.1),
    gyro_bias_drift_time_s=120.0,
    accel_bias_std_m_s2=0.002 * G,
)


@dataclass(frozen=True)
class ScenarioSettings:
    seed: int = 1
    rate_hz: float = 1000.0
    timestamp_jitter: float = 0.05  # 1 sigma, as a fraction of the sample period
    imu: ImuSettings = BENCHMARK_IMU
    wrist: WristMotionSettings = field(default_factory=lambda: WristMotionSettings(enabled=True))
    joints: JointMotionSettings = JointMotionSettings()


@dataclass(frozen=True)
class ScenarioChunk:
    """Consecutive samples: truth and what the IMUs report (sensor frames, after the wire's quantisation)."""

    time_s: np.ndarray  # (T,) sample times
    dt_s: np.ndarray  # (T,) interval since the previous sample
    angle_rad: np.ndarray  # (T, 12) true joint angles
    velocity_rad_s: np.ndarray  # (T, 12)
    palm_base_in_world: np.ndarray  # (T, 3, 3)
    accel_m_s2: np.ndarray  # (T, 13, 3)
    gyro_rad_s: np.ndarray  # (T, 13, 3)
    valid: np.ndarray  # (T, 13)


class Scenario:
    """A seeded run, produced chunk by chunk so a simulated hour needs no hour-sized arrays."""

    def __init__(
        self, settings: ScenarioSettings, kinematics: HandKinematics, reach_rad: np.ndarray, start_rad: np.ndarray
    ) -> None:
        self.settings = settings
        self.kinematics = kinematics
        self.rng = np.random.default_rng(settings.seed)
        self.imus = ImuBank(settings.imu, kinematics, self.rng)
        self.wrist = WristMotion(settings.wrist, self.rng)
        self.scale = TelemetryScale.for_ranges(settings.imu.accel_range_g, settings.imu.gyro_range_dps)
        self.reach_rad = np.asarray(reach_rad, dtype=np.float64)  # (12, 2) low, high
        self._stage = np.array([start_rad, start_rad], dtype=np.float64)  # the two lag states
        self._angle = np.array(start_rad, dtype=np.float64)
        self._target = np.array(start_rad, dtype=np.float64)
        self._next_switch_s = self.rng.uniform(*settings.joints.hold_s, NUM_JOINTS)
        self._time_s = 0.0  # nominal time of the last sample; its jitter is _jitter_s
        self._jitter_s = 0.0
        self._accelerations = PointAccelerations()

    def chunk(self, samples: int) -> ScenarioChunk:
        s = self.settings
        period = 1.0 / s.rate_hz
        jitter = np.clip(self.rng.normal(0.0, s.timestamp_jitter, samples), -0.45, 0.45) * period
        time_s = self._time_s + period * np.arange(1, samples + 1) + jitter
        dt_s = np.diff(time_s, prepend=self._time_s + self._jitter_s)
        self._time_s = float(self._time_s + period * samples)
        self._jitter_s = float(jitter[-1])
        angle, velocity = self._joint_motion(time_s, dt_s)
        wrist, palm_rate = self.wrist.orientation(time_s)
        palm = self.kinematics.palm_base_in_world @ wrist
        world, omega = self.kinematics.segment_motion(angle, velocity, palm, palm_rate)
        accel_world = self._accelerations.update(self.kinematics.imu_positions(world), dt_s)
        accel_world += self.wrist.acceleration_m_s2(time_s)[:, None, :]
        bias = self.imus.advance_bias(dt_s)
        accel, gyro, valid = self.imus.sample(world, omega, accel_world, bias)
        return ScenarioChunk(time_s, dt_s, angle, velocity, palm, *self._wire(accel, gyro), valid)

    def rest_chunk(self, samples: int) -> ScenarioChunk:
        """``samples`` of the hand held still in its current pose (wrist included), as a rest-period
        calibration would record them; the motion's clock does not advance, the gyro biases do."""
        period = 1.0 / self.settings.rate_hz
        dt_s = np.full(samples, period)
        time_s = self._time_s - period * np.arange(samples, 0, -1)
        wrist, _ = self.wrist.orientation(np.array([self._time_s]))
        palm = np.repeat(self.kinematics.palm_base_in_world @ wrist, samples, axis=0)
        angle = np.repeat(self._angle[None], samples, axis=0)
        world, omega = self.kinematics.segment_motion(angle, np.zeros_like(angle), palm, np.zeros((samples, 3)))
        accel, gyro, valid = self.imus.sample(
            world, omega, np.zeros((samples, NUM_IMUS, 3)), self.imus.advance_bias(dt_s)
        )
        return ScenarioChunk(time_s, dt_s, angle, np.zeros_like(angle), palm, *self._wire(accel, gyro), valid)

    def _wire(self, accel: np.ndarray, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What arrives after the wire's quantisation and saturation."""
        raw = self.scale.raw_from_si(accel.reshape(-1, 3), gyro.reshape(-1, 3))
        return self.scale.accel_m_s2(raw).reshape(accel.shape), self.scale.gyro_rad_s(raw).reshape(gyro.shape)

    def _joint_motion(self, time_s: np.ndarray, dt_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = self.settings.joints
        low, high = self.reach_rad[:, 0], self.reach_rad[:, 1]
        angle = np.empty((time_s.size, NUM_JOINTS))
        tau1, tau2 = m.time_constants_s
        for k, (t, dt) in enumerate(zip(time_s, dt_s, strict=True)):  # a recursive filter: one vector step per sample
            switch = t >= self._next_switch_s
            if switch.any():
                self._target = np.where(switch, self.rng.uniform(low, high), self._target)
                self._next_switch_s = np.where(switch, t + self.rng.uniform(*m.hold_s, NUM_JOINTS), self._next_switch_s)
            step = np.clip(
                (self._target - self._stage[0]) * (dt / tau1), -m.max_speed_rad_s * dt, m.max_speed_rad_s * dt
            )
            self._stage[0] += step
            self._stage[1] += (self._stage[0] - self._stage[1]) * (dt / tau2)
            angle[k] = self._stage[1]
        previous = np.vstack([self._angle, angle[:-1]])
        self._angle = angle[-1].copy()
        return angle, (angle - previous) / dt_s[:, None]


def hand_reach_rad(model: HandModel) -> np.ndarray:
    """Each joint's reach (12, 2) between all chambers at -50 kPa and all at +140 kPa (AOB model)."""
    low = model.equilibrium(np.full(NUM_JOINTS, DEFAULT_MIN_PRESSURE_PA)).angle_rad
    high = model.equilibrium(np.full(NUM_JOINTS, DEFAULT_MAX_PRESSURE_PA)).angle_rad
    return np.stack([np.minimum(low, high), np.maximum(low, high)], axis=1)
