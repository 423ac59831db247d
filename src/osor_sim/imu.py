"""Raw 6-axis IMU samples from the true motion of the hand's segments.

Each IMU measures, in its own sensor frame (``M_i``: segment from sensor, the configured mounting
times a small seeded mounting error):

* specific force ``f = M_i^T R_i^T (a_i - g) + b_a + n_a``: gravity and the linear acceleration
  ``a_i`` of the IMU's point (wrist motion, lever arms of turning segments);
* angular rate ``w = M_i^T w_i + b_g(t) + n_g``, the bias ``b_g(t)`` a constant part plus a slowly
  drifting first-order Gauss-Markov part (bounded, like a real gyro's bias instability).

Quantisation and saturation are the wire's (``TelemetryScale.raw_from_si``); a sample may be
dropped (flagged invalid). Every function takes a leading time axis, so the live simulator
(the ticks of one wake-up at once) and offline scenarios (a whole run at once) share this code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_kinematics import HandKinematics
from osor_kinematics import quaternion as quat
from osor_kinematics.hand import GRAVITY_WORLD_M_S2
from osor_kinematics.rotations import from_yaw_pitch_roll
from osor_msgs_py.layout import NUM_IMUS


@dataclass(frozen=True)
class ImuSettings:
    accel_range_g: int = 16
    gyro_range_dps: int = 2000
    accel_noise_m_s2: float = 0.05  # white noise per sample, 1 sigma per axis
    gyro_noise_rad_s: float = 0.005
    gyro_bias_std_rad_s: float = 0.002  # constant part, drawn once per IMU and axis
    gyro_bias_drift_std_rad_s: float = 0.0  # stationary 1 sigma of the drifting part
    gyro_bias_drift_time_s: float = 300.0  # its correlation time
    accel_bias_std_m_s2: float = 0.0  # constant, per IMU and axis
    mounting_error_std_rad: float = 0.0  # the chips sit this far (per axis) from the configured mounting
    drop_probability: float = 0.0  # each IMU sample is lost with this probability
    timestamp_jitter_s: float = 0.0  # 1 sigma of each frame's timestamp around its true sampling time
    quaternion_imus: tuple[int, ...] = ()  # IMUs that fuse on board and send orientation quaternions
    absent_imus: tuple[int, ...] = ()  # IMUs not fitted (a scene's): never sampled, flagged invalid
    fusion_noise_rad: float = np.deg2rad(0.2)  # their orientation error, 1 sigma per axis ...
    fusion_noise_time_s: float = 1.0  # ... slowly varying (an on-board filter's output is smooth)
    fusion_heading_drift_rad_s: float = np.deg2rad(0.5)  # 1 sigma of each one's heading drift rate


class ImuBank:
    """The 13 IMUs of one simulated hand: their mountings and biases, drawn from ``rng`` once."""

    def __init__(
        self,
        settings: ImuSettings,
        kinematics: HandKinematics,
        rng: np.random.Generator,
        noise_rng: np.random.Generator | None = None,
    ) -> None:
        """Mountings and biases are drawn from ``rng``; each sample's noise, bias drift and drops
        from ``noise_rng`` (default: ``rng`` too)."""
        self.settings = settings
        self.rng = rng if noise_rng is None else noise_rng
        error = from_yaw_pitch_roll(rng.normal(0.0, settings.mounting_error_std_rad, (NUM_IMUS, 3)))
        self.mounting = kinematics.imu_mounting @ error  # true segment-from-sensor rotations
        self.gyro_bias_constant_rad_s = rng.normal(0.0, settings.gyro_bias_std_rad_s, (NUM_IMUS, 3))
        self.gyro_bias_drift_rad_s = rng.normal(0.0, settings.gyro_bias_drift_std_rad_s, (NUM_IMUS, 3))
        self.accel_bias_m_s2 = rng.normal(0.0, settings.accel_bias_std_m_s2, (NUM_IMUS, 3))
        self.fused = np.zeros(NUM_IMUS, dtype=bool)
        self.fused[list(settings.quaternion_imus)] = True
        self.present = np.ones(NUM_IMUS, dtype=bool)
        self.present[list(settings.absent_imus)] = False
        self._present_index = np.flatnonzero(self.present)
        self._heading_rate_rad_s = rng.normal(0.0, settings.fusion_heading_drift_rad_s, int(self.fused.sum()))
        self._fusion_error_rad = rng.normal(0.0, settings.fusion_noise_rad, (int(self.fused.sum()), 3))
        self._fusion_time_s = 0.0

    def advance_bias(self, dt_s: np.ndarray) -> np.ndarray:
        """Gyro bias after each of the intervals ``dt_s`` (shape (T,)): (T, 13, 3), state advanced.

        The drifting part is exactly discretised: ``b <- phi b + sqrt(1 - phi^2) sigma n``."""
        s = self.settings
        dt_s = np.atleast_1d(np.asarray(dt_s, dtype=np.float64))
        if s.gyro_bias_drift_std_rad_s == 0.0:
            return np.broadcast_to(self.gyro_bias_constant_rad_s, (dt_s.size, NUM_IMUS, 3))
        phi = np.exp(-dt_s / s.gyro_bias_drift_time_s)
        if dt_s.size == 1:  # a single tick (ticks_per_wake: 1), without the recursion's bookkeeping
            kick = np.sqrt(1.0 - phi[0] ** 2) * s.gyro_bias_drift_std_rad_s * self.rng.normal(0.0, 1.0, (NUM_IMUS, 3))
            self.gyro_bias_drift_rad_s = phi[0] * self.gyro_bias_drift_rad_s + kick
            return (self.gyro_bias_drift_rad_s + self.gyro_bias_constant_rad_s)[None]
        kick = np.sqrt(1.0 - phi**2)[:, None, None] * s.gyro_bias_drift_std_rad_s
        kick = kick * self.rng.normal(0.0, 1.0, (dt_s.size, NUM_IMUS, 3))
        out = np.empty((dt_s.size, NUM_IMUS, 3))
        drift = self.gyro_bias_drift_rad_s
        for k in range(dt_s.size):  # an AR(1) recursion; one vector step per sample
            drift = phi[k] * drift + kick[k]
            out[k] = drift
        self.gyro_bias_drift_rad_s = drift
        return out + self.gyro_bias_constant_rad_s

    def sample(
        self,
        world_from_segment: np.ndarray,
        body_rate_rad_s: np.ndarray,
        accel_world_m_s2: np.ndarray,
        gyro_bias_rad_s: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(specific force m/s^2, angular rate rad/s, valid) in the sensor frames, each (..., 13, ...).

        Inputs: segment orientations (..., 13, 3, 3), segment body rates (..., 13, 3), the IMU points'
        world accelerations (..., 13, 3) and the gyro bias (..., 13, 3). Absent IMUs are not computed:
        zeros, flagged invalid."""
        if self.present.all():
            return self._sample(world_from_segment, body_rate_rad_s, accel_world_m_s2, gyro_bias_rad_s, slice(None))
        shape = body_rate_rad_s.shape
        accel, gyro, valid = np.zeros(shape), np.zeros(shape), np.zeros(shape[:-1], dtype=bool)
        present = self._present_index
        accel[..., present, :], gyro[..., present, :], valid[..., present] = self._sample(
            world_from_segment[..., present, :, :],
            body_rate_rad_s[..., present, :],
            accel_world_m_s2[..., present, :],
            gyro_bias_rad_s[..., present, :],
            present,
        )
        return accel, gyro, valid

    def _sample(
        self,
        world_from_segment: np.ndarray,
        body_rate_rad_s: np.ndarray,
        accel_world_m_s2: np.ndarray,
        gyro_bias_rad_s: np.ndarray,
        imus: np.ndarray | slice,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.settings
        mounting = self.mounting[imus]
        # f = (R M)^T (a - g) and w = M^T omega, as row vectors: v^T (R M) and omega^T M.
        force = ((accel_world_m_s2 - GRAVITY_WORLD_M_S2)[..., None, :] @ (world_from_segment @ mounting))[..., 0, :]
        rate = (body_rate_rad_s[..., None, :] @ mounting)[..., 0, :]
        noise = self.rng.normal(0.0, 1.0, (2, *force.shape))
        accel = force + self.accel_bias_m_s2[imus] + s.accel_noise_m_s2 * noise[0]
        gyro = rate + gyro_bias_rad_s + s.gyro_noise_rad_s * noise[1]
        valid = np.ones(force.shape[:-1], dtype=bool)
        if s.drop_probability > 0.0:
            valid = self.rng.random(valid.shape) >= s.drop_probability
        return accel, gyro, valid

    def fused_orientations(self, world_from_segment: np.ndarray, time_s: float) -> np.ndarray:
        """What the on-board fusion of each quaternion IMU reports now: world-from-sensor (k, 4)
        wxyz, off by its own drifting heading (about world z) and a slowly varying error."""
        s = self.settings
        phi = np.exp(-max(time_s - self._fusion_time_s, 0.0) / s.fusion_noise_time_s)
        kick = np.sqrt(1.0 - phi**2) * s.fusion_noise_rad * self.rng.normal(0.0, 1.0, self._fusion_error_rad.shape)
        self._fusion_error_rad = phi * self._fusion_error_rad + kick
        self._fusion_time_s = time_s
        heading = self._heading_rate_rad_s * time_s
        drift = quat.from_rotation_vector(heading[:, None] * np.array([0.0, 0.0, 1.0]))  # about world z
        sensor = quat.from_matrix(world_from_segment[self.fused] @ self.mounting[self.fused])
        return quat.multiply(quat.multiply(drift, sensor), quat.from_rotation_vector(self._fusion_error_rad))


class PointAccelerations:
    """World accelerations of the 13 IMU points from their positions, by backward second
    differences over (possibly uneven) sample intervals; zero until two samples exist."""

    def __init__(self) -> None:
        self._previous = np.zeros((0, NUM_IMUS, 3))  # up to the last two positions
        self._previous_dt_s = np.zeros(0)  # the interval before each of them

    def update(self, positions_m: np.ndarray, dt_s: np.ndarray) -> np.ndarray:
        """Accelerations (T, 13, 3) at positions (T, 13, 3) sampled ``dt_s`` (T,) after each previous one."""
        known = self._previous.shape[0]
        if known == 2 and positions_m.shape[0] == 1:  # a single tick (ticks_per_wake: 1): one new sample
            before, last = self._previous
            dt_last, dt_now = float(self._previous_dt_s[1]), float(dt_s[0])
            now = positions_m[0]
            accel = ((now - last) * (2.0 / (dt_now * (dt_now + dt_last)))) - (last - before) * (
                2.0 / (dt_last * (dt_now + dt_last))
            )
            self._previous[0], self._previous[1] = last, now
            self._previous_dt_s[0], self._previous_dt_s[1] = dt_last, dt_now
            return accel[None]
        history = np.concatenate([self._previous, positions_m])
        dts = np.concatenate([self._previous_dt_s, dt_s])
        accel = np.zeros_like(positions_m)
        k = np.arange(max(2, known), history.shape[0])  # samples with two predecessors
        if k.size:
            v_now = (history[k] - history[k - 1]) / dts[k][:, None, None]
            v_before = (history[k - 1] - history[k - 2]) / dts[k - 1][:, None, None]
            accel[k - known] = 2.0 * (v_now - v_before) / (dts[k] + dts[k - 1])[:, None, None]
        self._previous, self._previous_dt_s = history[-2:].copy(), dts[-2:].copy()
        return accel
