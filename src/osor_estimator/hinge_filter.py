"""Joint angles from 13 IMUs: one two-state Kalman filter per hinge, all 12 in one vectorised step.

Why a hinge filter and not 13 AHRS: a 6-axis AHRS cannot observe its heading, so each IMU's
heading drifts with its own gyro bias and reaches the joint angle whenever a hinge turns toward
vertical. A joint is one rotational DOF about a known axis, and everything it needs is relative:

* **Rate.** The child's and the parent's angular rates, both on the hinge axis, differ by the
  joint rate: ``r = w_c[y] - w_p[y]`` (frames: ``JointFrames``). A rotation about y leaves the y
  component alone, so the joint-rate bias ``b = b_c[y] - (A^T b_p)[y]`` is one constant per joint,
  whatever the pose: the filter's second state, estimated online.
* **Angle.** Any vector common to both segments (gravity, plus the wrist's linear acceleration)
  has in-plane direction ``psi(v) = atan2(-v_z, v_x)``, and ``q = psi(f_p) - psi(f_c)``. Its noise is
  ``sigma_f^2 (1/rho_p^2 + 1/rho_c^2)`` with ``rho`` the in-plane magnitudes, so the filter weighs
  it by how much of the common vector lies in the hinge plane; a hinge within about 3 deg of
  vertical is not measured at all (its in-plane part is the chips' noise and bias), and the bias
  learnt before keeps the gyro path accurate until it turns back. A joint whose hinge is vertical
  from the start stays unknown until it turns.
* **Dynamics.** Turning segments accelerate their IMUs differently: each IMU's lever-arm
  acceleration ``w' x r + w x (w x r)`` (gyro rates, the kinematics' IMU positions) is removed, so
  both forces are the hinge point's. The angular acceleration ``w'`` is the gyro's difference
  since the previous angle measurement, not since the previous sample: differentiating noise over
  one 1-ms sample would add ``sqrt(2) sigma_g / dt`` of it, about 0.2 g on a 4-cm lever at a
  0.1 deg/s/sqrt(Hz) gyro. What remains of that noise, ``2 sigma_g^2 |r|^2 / T^2`` over the
  baseline ``T``, is part of each IMU's force noise. Accelerations the model misses show in the
  out-of-plane and radial parts, ``|f_c[y] - f_p[y]|`` and ``|rho_c - rho_p|``, which inflate
  the measurement noise (acceleration rejection by evidence, not by a threshold on |f| - g);
  innovations beyond ``gate_sigma`` are rejected, and a joint that rejects everything for
  ``reacquire_after_s`` forgets its angle and re-acquires it (a wrong first lock cannot persist).
* **Accelerometer bias.** A chip's bias in the hinge plane turns the in-plane direction by about
  ``b / rho``. The two in-plane magnitudes of the common vector are equal, whatever the angle,
  so their difference measures the two biases' components along the common vector; as the hinge
  plane turns against gravity those components change, and the in-plane biases of both chips
  (four numbers per joint) are learnt by recursive least squares from that difference alone,
  then removed before the angle is measured. Noise across a force lengthens its magnitude by
  ``var / 2 rho`` on average, and that part of the lever-arm term's noise differs between a long
  and a short lever, so it is taken off each magnitude first: the noise itself is not learnt as a
  bias. Only joints that are still, with every joint they hang from, learn: the accelerations of
  a moving finger that gyro differences miss are larger than the biases.
* **Mountings.** With ``mounting_std_rad`` set, each joint learns how far its hinge axis is tilted
  in its two chips from their gyros alone (``axis_tilt``), and projects on the frames so turned. A
  chip turned about the hinge itself is a constant offset of the angle that no IMU data reveals.
* **Continuity.** Innovations are wrapped to (-pi, pi]; the angle itself never is.
* **Bad samples.** NaN, inf, saturated or invalid samples contribute nothing. A parent IMU's
  missing gyro sample is its last one, for up to ``gyro_hold_s`` (parents turn more slowly than
  what hangs from them); a joint whose child's is missing coasts on its last rate, fading to a
  hold within ``coast_time_s``, and its uncertainty grows, observable in ``angle_std_rad``. When
  the IMU reports again, the gap is redone as a straight line from the rate before it to the new
  one: a joint that starts or stops moving in a gap has mostly accelerated.
* **Absent IMUs.** An IMU the hand does not have (``absent_imus``) is not a bad sample: whatever
  arrives for it is ignored, the joints that need it are never measured and never report a known
  rate, and the other joints keep the batched path that a bad sample would turn off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from osor_kinematics.hand import STANDARD_GRAVITY_M_S2
from osor_msgs_py.layout import NUM_IMUS, NUM_JOINTS

from .axis_tilt import AxisTilts
from .frames import JointFrames


@dataclass(frozen=True)
class EstimatorSettings:
    """Settings of the hinge filter (see the README's table)."""

    gyro_noise_rad_s: float = 0.005  # per-sample gyro noise, 1 sigma per axis
    accel_noise_m_s2: float = 0.05  # per-sample specific-force noise, 1 sigma per axis
    bias_drift_rad_s_per_sqrt_s: float = 2e-4  # random walk allowed for each joint-rate bias
    initial_bias_std_rad_s: float = 0.03  # prior on each joint-rate bias
    initial_angle_std_rad: float = 2.0  # prior on each angle before gravity has been seen
    dynamic_noise_gain: float = 1.0  # weight of the two IMUs' disagreement in the angle noise
    gate_sigma: float = 5.0  # innovations beyond this many sigma are rejected ...
    reacquire_after_s: float = 0.25  # ... but this long without an accepted one resets the angle's prior
    gyro_hold_s: float = 0.1  # a parent IMU's missing gyro samples are its last one for this long
    coast_time_s: float = 0.2  # while a joint's rate is unknown, its last rate is kept, fading ...
    joint_accel_std_rad_s2: float = 50.0  # ... and its uncertainty grows at this joint acceleration ...
    max_joint_rate_rad_s: float = 10.0  # ... up to this joint rate
    gravity_every: int = 2  # fuse the angle measurement on every n-th sample at most (cheaper)
    accel_bias_std_m_s2: float = 0.0  # prior on each chip's accelerometer bias in a hinge plane, per axis ...
    accel_bias_drift_m_s2_per_sqrt_s: float = 1e-4  # ... and the random walk it may take ...
    still_rate_rad_s: float = 0.05  # ... learnt while a joint and those it hangs from turn slower than this
    mounting_std_rad: float = 0.0  # prior on each chip's hinge-axis tilt, per axis; > 0 learns the tilts

    def __post_init__(self) -> None:
        if not (isinstance(self.gravity_every, int) and self.gravity_every >= 1):
            raise ValueError(f"gravity_every must be an integer >= 1, got {self.gravity_every!r}")
        for name in ("accel_bias_std_m_s2", "accel_bias_drift_m_s2_per_sqrt_s", "still_rate_rad_s", "mounting_std_rad"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


#: Samples at or beyond this fraction of full scale count as saturated.
_SATURATION_FRACTION = 0.999
#: A joint's rate for the stillness that bias learning needs is its mean rate between angle
#: measurements, averaged over this long (s): a still finger, not one between two gyro samples.
_STILL_AVERAGE_S = 0.02
#: A hinge is measured only while the common force's in-plane part is at least this (m/s^2) in
#: both IMUs: nearer vertical, that part is the chips' noise and bias, whose direction says nothing
#: of the angle however many samples agree on it (a bias is the same in each). 0.05 g: a hinge
#: 3 deg or more from vertical; a 2-mg bias then turns the direction by 2 deg at most.
_MIN_IN_PLANE_M_S2 = 0.05 * STANDARD_GRAVITY_M_S2
#: Accelerometer biases are learnt only from measurements whose force noise is at most this many
#: times the two accelerometers' own: beyond it the lever-arm term's noise (a gyro difference over a
#: short baseline) dominates, and what it leaves in the magnitudes beyond their first-order
#: correction outweighs what they tell of a bias a few mg in size.
_QUIET_NOISE_RATIO = 10.0


def _hangs_from(frames: JointFrames) -> np.ndarray:
    """(12, 12) bool: ``[j, i]`` when joint ``i`` is ``j`` or one of the joints ``j`` hangs from
    (the joint whose child IMU is ``j``'s parent IMU, and so on to the palm base)."""
    parent_joint = frames.child_imu[None, :] == frames.parent_imu[:, None]  # [j, i]: i is j's parent joint
    chain = np.eye(NUM_JOINTS, dtype=bool)
    for _ in range(NUM_JOINTS):
        chain = chain | (chain @ parent_joint)
    return chain


class HingeFilter:
    """State per joint: angle, joint-rate bias, their 2x2 covariance, and what the last step used.

    ``initial_angle_rad`` is the prior (for example the vented hand's rest angles);
    ``full_scale`` is (accelerometer m/s^2, gyroscope rad/s), for saturation checks;
    ``gravity_only_imus`` (13,) marks IMUs whose "specific force" is fused gravity
    (``QuaternionImus``), so no lever-arm acceleration is removed from them;
    ``absent_imus`` (13,) marks IMUs the hand does not have.
    """

    def __init__(
        self,
        frames: JointFrames,
        settings: EstimatorSettings = EstimatorSettings(),
        initial_angle_rad: np.ndarray | None = None,
        *,
        full_scale: tuple[float, float] = (16.0 * STANDARD_GRAVITY_M_S2, np.deg2rad(2000.0)),
        gravity_only_imus: np.ndarray | None = None,
        absent_imus: np.ndarray | None = None,
    ) -> None:
        self.settings = settings
        # Rows 0..11: each joint's parent IMU, rows 12..23: its child IMU.
        self._parent_imu, self._child_imu = frames.parent_imu, frames.child_imu
        self._pair_imus = np.concatenate([frames.parent_imu, frames.child_imu])
        rotation = np.concatenate([frames.parent_from_sensor, frames.child_from_sensor])  # (24, 3, 3)
        self._full_scale = np.array([full_scale[0]] * 3 + [full_scale[1]] * 3) * _SATURATION_FRACTION
        self.angle_rad = np.zeros(NUM_JOINTS) if initial_angle_rad is None else np.array(initial_angle_rad, float)
        self.bias_rad_s = np.zeros(NUM_JOINTS)
        self.velocity_rad_s = np.zeros(NUM_JOINTS)
        self._p_aa = np.full(NUM_JOINTS, settings.initial_angle_std_rad**2)
        self._p_ab = np.zeros(NUM_JOINTS)
        self._p_bb = np.full(NUM_JOINTS, settings.initial_bias_std_rad_s**2)
        absent = np.zeros(NUM_IMUS, dtype=bool) if absent_imus is None else np.asarray(absent_imus, dtype=bool)
        self._absent = absent if absent.any() else None  # None: the usual hand, with nothing to mask
        self._present = ~absent
        # The joints both of whose IMUs are fitted: all of them, when every sample is good.
        self._measurable = self._present[frames.parent_imu] & self._present[frames.child_imu]
        self._none = np.zeros(NUM_JOINTS, dtype=bool)
        self._unmeasured = 0  # samples predicted since the last angle measurement
        self._outage_s = np.zeros(NUM_JOINTS)  # how long each joint's gyro rate has been unknown ...
        self._rate_before = np.zeros(NUM_JOINTS)  # ... the rate before it (rad/s) ...
        self._coasted_rad = np.zeros(NUM_JOINTS)  # ... what coasting has added since ...
        self._in_outage = False  # ... and whether any measurable joint's is unknown now
        self._last_gyro = np.zeros((NUM_IMUS, 3))  # each IMU's last gyro sample, and how long ago (s)
        self._fresh = self._since_gyro_s = np.zeros(NUM_IMUS)  # (never written in place)
        # Per joint, sum of t dt over the steps whose rate took a parent's sample held t old (s^2):
        # what a straight line to the parent's next sample corrects.
        self._held_moment_s2 = np.zeros(NUM_JOINTS)
        self._holding = False  # any of them pending
        self._rejecting_s = np.zeros(NUM_JOINTS)  # how long each joint has rejected every measurement
        self.reacquisitions = np.zeros(NUM_JOINTS, dtype=np.int64)  # observable: times each lost track
        self._lever_m = np.concatenate([frames.parent_lever_m, frames.child_lever_m])  # (24, 3) chip frames
        if gravity_only_imus is not None:  # IMUs reporting fused gravity feel no lever-arm acceleration
            self._lever_m[np.asarray(gravity_only_imus, dtype=bool)[self._pair_imus]] = 0.0
        # Per IMU and axis, the force noise of the lever-arm term per 1/T^2 of its baseline T: the gyro
        # noise at both ends of the baseline, on the lever.
        self._turn_var = 2.0 * settings.gyro_noise_rad_s**2 * np.einsum("ij,ij->i", self._lever_m, self._lever_m)
        self._init_force_bias(gravity_only_imus, _hangs_from(frames))
        # Each IMU's gyro rate where its angular acceleration is measured from, and how long ago:
        # taken at every angle measurement from the IMUs whose gyro sample was usable then.
        self._baseline_rate = np.zeros((2 * NUM_JOINTS, 3))
        self._clock_s = 0.0  # time integrated so far: what baselines are dated by
        self._baseline_taken_s = np.full(2 * NUM_JOINTS, -np.inf)  # none yet
        self._baseline_complete = False  # every row's baseline from the latest measurement
        self._since_measurement_s = 0.0  # time since the last angle measurement was fused
        self._measurement: tuple | None = None  # the arguments of a measurement held back (predict_batch)
        r = self._lever_m
        self._lever_cross = np.zeros((2 * NUM_JOINTS, 3, 3))  # lever_cross @ w = w x r
        self._lever_cross[:, 0, 1], self._lever_cross[:, 0, 2], self._lever_cross[:, 1, 2] = r[:, 2], -r[:, 1], r[:, 0]
        self._lever_cross -= np.swapaxes(self._lever_cross, 1, 2)
        self._set_frames(rotation)
        self._tilts = (
            AxisTilts(
                rotation,
                tilt_std_rad=settings.mounting_std_rad,
                gyro_bias_std_rad_s=settings.initial_bias_std_rad_s,
                bias_drift_rad_s_per_sqrt_s=settings.bias_drift_rad_s_per_sqrt_s,
                gyro_noise_rad_s=settings.gyro_noise_rad_s,
                gate_sigma=settings.gate_sigma,
            )
            if settings.mounting_std_rad > 0.0
            else None
        )
        # Observable per-step state:
        self.gravity_used = np.zeros(NUM_JOINTS, dtype=bool)  # an angle measurement was fused
        self.rate_known = np.zeros(NUM_JOINTS, dtype=bool)  # both gyros gave a usable sample
        self.rejected = np.zeros(NUM_JOINTS, dtype=bool)  # the measurement failed the gate
        self._noise_var = np.full(NUM_JOINTS, np.inf)

    def _init_force_bias(self, gravity_only_imus: np.ndarray | None, hangs_from: np.ndarray) -> None:
        """The accelerometer-bias estimates (module docstring), what their steps reuse, and the
        quiet baseline and stillness they need; ``hangs_from`` (12, 12) marks each joint's own row
        and the joints it hangs from."""
        settings = self.settings
        self._hangs_from = hangs_from
        self._mean_rate_rad_s = np.zeros(NUM_JOINTS)  # each joint's rate averaged over _STILL_AVERAGE_S
        self._angle_measured_rad = self.angle_rad.copy()  # the angles the last measurement left
        # Each joint's estimate of its parent's (rows 0..11) and child's (12..23) accelerometer bias
        # in the hinge plane (x - i z, as the forces), and per joint their 4x4 covariance over
        # (parent real, parent imaginary, child real, child imaginary). A joint with a chip that
        # reports fused gravity learns none: that chip has no accelerometer bias, and its
        # magnitude lacks the wrist's acceleration that the other's has.
        self._force_bias = np.zeros(2 * NUM_JOINTS, dtype=complex)
        self._force_bias_cov = np.tile(np.eye(4) * settings.accel_bias_std_m_s2**2, (NUM_JOINTS, 1, 1))
        learnt = np.ones(NUM_JOINTS)
        if gravity_only_imus is not None:
            fused = np.asarray(gravity_only_imus, dtype=bool)
            learnt[fused[self._parent_imu] | fused[self._child_imu]] = 0.0
        # A bias's slope in the magnitudes' difference: minus the parent's unit force, plus the child's.
        self._bias_slope_sign = np.stack([-learnt, learnt], axis=1).astype(complex)
        self._bias_slope = np.empty((NUM_JOINTS, 2), dtype=complex)
        self._bias_walk = settings.accel_bias_drift_m_s2_per_sqrt_s**2 * np.eye(4)
        self._accel_pair_var = 2.0 * settings.accel_noise_m_s2**2
        self._learns_force_bias = settings.accel_bias_std_m_s2 > 0.0
        # No angle is measured sooner after the last, while biases are learnt.
        self._quiet_after_s = self._quiet_baseline_s() if self._learns_force_bias else 0.0

    def _set_frames(self, rotation: np.ndarray) -> None:
        """Project on the frames ``rotation`` (24, 3, 3): each joint's parent rows, then its child rows."""
        # The hinge plane as a complex number x - i z (its argument is psi), and the hinge axis y.
        self._plane_row = rotation[:, 0, :] - 1j * rotation[:, 2, :]
        self._axis_row = np.ascontiguousarray(rotation[:, 1, :])
        # Projection rows (24, 2, 6): the hinge plane as a complex row and the hinge axis, next to
        # the same rows times [r]x (so that row . (w' x r) = (row [r]x) . w'): one product projects
        # both the force part and the angular-acceleration part of the hinge point's force.
        rows = np.stack([self._plane_row, self._axis_row.astype(complex)], axis=1)
        self._rows = np.concatenate([rows, rows @ self._lever_cross], axis=2)
        # The lever-arm noise across a force's in-plane direction t (what lengthens its magnitude
        # on average): w' noise n turns into n x r, whose covariance is var (|r|^2 I - r r^T), so
        # along t it is var (|r|^2 - (t . r)^2): the per-axis force noise less var (t . r)^2, with
        # the lever in the plane as x - i z.
        self._lever_in_plane_conj = np.einsum("ib,ib->i", self._plane_row, self._lever_m).conj()

    def _quiet_baseline_s(self) -> float:
        """The shortest time between angle measurements over which the gyro difference's noise on
        every measured joint's levers stays within ``_QUIET_NOISE_RATIO`` of the accelerometers' own.

        A shorter baseline only adds measurements the lever-arm noise swamps (a noisy gyro sampled
        fast): each is worth less than the longer one it replaces, and none is quiet enough to learn
        accelerometer biases from. At the usual rates and gyro noise this is shorter than
        ``gravity_every`` samples, which then decide alone."""
        pair_turn_var = self._turn_var[:NUM_JOINTS] + self._turn_var[NUM_JOINTS:]
        allowed_var = (_QUIET_NOISE_RATIO - 1.0) * self._accel_pair_var
        if not (self._measurable.any() and allowed_var > 0.0):
            return 0.0
        return float(np.sqrt(pair_turn_var[self._measurable].max() / allowed_var))

    @property
    def angle_std_rad(self) -> np.ndarray:
        return np.sqrt(self._p_aa)

    @property
    def bias_std_rad_s(self) -> np.ndarray:
        return np.sqrt(self._p_bb)

    @property
    def accel_bias_in_plane_m_s2(self) -> np.ndarray:
        """(12, 2) complex: what each joint has learnt of its parent's and its child's accelerometer
        bias in its hinge plane, as ``x - i z`` of the joint's (parent) or child's frame."""
        return self._force_bias.reshape(2, NUM_JOINTS).T

    @property
    def axis_tilt_rad(self) -> np.ndarray:
        """(12, 4) how far each joint's hinge axis is learnt to be tilted in its chips (rad; zero
        unless ``mounting_std_rad`` > 0): the parent's frame about the joint frame's x and z, then
        the child's about the child segment frame's x and z (``axis_tilt``)."""
        return np.zeros((NUM_JOINTS, 4)) if self._tilts is None else self._tilts.tilt_rad.copy()

    @property
    def measurement_std_rad(self) -> np.ndarray:
        """1 sigma of the last angle measurement per joint (rad; large when the hinge is near vertical)."""
        return np.sqrt(self._noise_var)

    def update(
        self,
        accel_m_s2: np.ndarray,
        gyro_rad_s: np.ndarray,
        imu_valid: np.ndarray,
        dt_s: float,
        *,
        defer_measurement: bool = False,
    ) -> None:
        """Fuse one sample of all 13 IMUs (sensor frames) taken ``dt_s`` after the previous one
        (with ``defer_measurement``, its angle measurement waits for :meth:`measure_pending`)."""
        self._measurement = None  # one held back and never fused is stale now
        if not (np.isfinite(dt_s) and dt_s > 0.0):
            return  # no time has passed that could be integrated; nothing is fused
        self._since_measurement_s += dt_s
        self._clock_s += dt_s
        sample = np.concatenate((accel_m_s2, gyro_rad_s), axis=1)  # (13, 6)
        valid = imu_valid
        if self._absent is not None:
            sample[self._absent] = 0.0
            valid = imu_valid | self._absent
        good = np.abs(sample) < self._full_scale  # False for NaN and inf too
        if good.all() and valid.all() and not self._holding:
            pair = sample[self._pair_imus]
            rate_known = usable = self._measurable
            gyro_rows = None  # every row's gyro sample usable
            self._last_gyro, self._since_gyro_s = sample[:, 3:], self._fresh
        else:
            ok = good.reshape(-1, 2, 3).all(axis=2) & (imu_valid & self._present)[:, None]  # (13, [accel, gyro])
            filled = np.where(good, sample, 0.0)
            rate_known = self._hold_parents(filled, ok[:, 1], dt_s)
            pair = filled[self._pair_imus]
            measured = ok[self._parent_imu, 1] & ok[self._child_imu, 1]
            # The lever-arm term needs both gyros now (w) and at the baseline (w').
            usable = ok[self._parent_imu, 0] & ok[self._child_imu, 0] & measured
            gyro_rows = ok[self._pair_imus, 1]
        rate = pair[:, 3:]
        rate_y = np.einsum("ib,ib->i", self._axis_row, rate)
        self._predict(rate_y[NUM_JOINTS:] - rate_y[:NUM_JOINTS], rate_known, dt_s)
        self._unmeasured += 1
        if self._measurement_due(dt_s):
            self._unmeasured = 0
            if not self._baseline_complete:
                usable = usable & self._baseline_fresh()
            self._measurement = (pair[:, :3], rate, self._baseline_rate, self._baseline_ages(), usable)
            self._take_baseline(rate, gyro_rows)
            if not defer_measurement:
                self.measure_pending()
        else:
            self.gravity_used = self.rejected = self._none

    def update_batch(
        self, accel_m_s2: np.ndarray, gyro_rad_s: np.ndarray, imu_valid: np.ndarray, dt_s: np.ndarray
    ) -> None:
        """Fuse ``n`` consecutive samples, (n, 13, 3), (n, 13, 3), (n, 13) and (n,), in one step:
        :meth:`predict_batch`, then :meth:`measure_pending`."""
        self.predict_batch(accel_m_s2, gyro_rad_s, imu_valid, dt_s)
        self.measure_pending()

    def predict_batch(
        self, accel_m_s2: np.ndarray, gyro_rad_s: np.ndarray, imu_valid: np.ndarray, dt_s: np.ndarray
    ) -> None:
        """Integrate ``n`` consecutive samples; hold back the angle measurement their batch is due.

        Every gyro sample is integrated (the prediction through n steps has a closed form); the
        angle is measured at most once, on the last sample, if ``gravity_every`` samples have been
        predicted since the last measurement. That measurement waits for :meth:`measure_pending`,
        so a caller can publish the prediction first: the measurement is most of a batch's cost,
        and fusing it a moment later changes nothing else. A batch of ``gravity_every`` clean
        samples, with its measurement, gives exactly what as many :meth:`update` calls give, for
        about the cost of two. A batch with any bad sample (invalid, saturated, non-finite, or a dt
        that is not positive) is fused sample by sample, measurements included.
        """
        self._measurement = None  # one held back and never fused is stale now
        if len(dt_s) == 1:
            self.update(accel_m_s2[0], gyro_rad_s[0], imu_valid[0], float(dt_s[0]), defer_measurement=True)
            return
        sample = np.concatenate((accel_m_s2, gyro_rad_s), axis=2)  # (n, 13, 6)
        if self._absent is not None:
            sample[:, self._absent] = 0.0
            imu_valid = imu_valid | self._absent
        clean = (
            self._baseline_complete
            and not self._in_outage
            and not self._holding
            and imu_valid.all()
            and (np.abs(sample) < self._full_scale).all()
            and dt_s.min() > 0.0
            and math.isfinite(total_s := float(dt_s.sum()))
        )
        if not clean:
            for k in range(len(dt_s)):
                self.update(accel_m_s2[k], gyro_rad_s[k], imu_valid[k], float(dt_s[k]))
            return
        pair = sample[:, self._pair_imus]  # (n, 24, 6)
        rate = pair[:, :, 3:]
        rate_y = np.einsum("ib,nib->ni", self._axis_row, rate)
        self._predict_clean(rate_y[:, NUM_JOINTS:] - rate_y[:, :NUM_JOINTS], dt_s, total_s)
        self._last_gyro, self._since_gyro_s = sample[-1, :, 3:], self._fresh
        self._since_measurement_s += total_s
        self._clock_s += total_s
        self._unmeasured += len(dt_s)
        if self._measurement_due(float(dt_s[-1])):
            self._unmeasured = 0
            baseline = (self._baseline_rate, self._baseline_ages())
            self._measurement = (pair[-1, :, :3], rate[-1], *baseline, self._measurable)
            self._take_baseline(rate[-1], None)
        else:
            self.gravity_used = self.rejected = self._none

    def _measurement_due(self, last_dt_s: float) -> bool:
        """Whether the angle is measured on the sample just predicted (``last_dt_s`` after the one
        before): once ``gravity_every`` samples have been, on the sample nearest the end of a quiet
        baseline (``_quiet_after_s``) since the last measurement."""
        return (
            self._unmeasured >= self.settings.gravity_every
            and self._since_measurement_s + 0.5 * last_dt_s >= self._quiet_after_s
        )

    def measure_pending(self) -> None:
        """Fuse the angle measurement :meth:`predict_batch` held back, if it held one."""
        if self._measurement is not None:
            self._measure_hinge_force(*self._measurement)
            self._measurement = None

    def _baseline_ages(self) -> float | np.ndarray:
        """How long ago each row's baseline was taken: one number while they were taken together."""
        if self._baseline_complete:
            return self._clock_s - float(self._baseline_taken_s[0])
        return self._clock_s - self._baseline_taken_s

    def _take_baseline(self, rate: np.ndarray, gyro_rows: np.ndarray | None) -> None:
        """Measure later angular accelerations from ``rate`` (24, 3), on the rows whose gyro
        sample was usable (``gyro_rows``, None: all)."""
        if gyro_rows is None:
            self._baseline_rate = rate
            self._baseline_taken_s[:] = self._clock_s
            self._baseline_complete = True
        else:
            self._baseline_rate = np.where(gyro_rows[:, None], rate, self._baseline_rate)
            self._baseline_taken_s = np.where(gyro_rows, self._clock_s, self._baseline_taken_s)
            self._baseline_complete = False

    def _baseline_fresh(self) -> np.ndarray:
        """Joints (12,) whose two baselines are recent enough for an angular acceleration: at
        most twice the time since the last measurement (a gyro that missed the last one), not an
        average over an outage, in which the joint's acceleration can have changed sign."""
        fresh = self._clock_s - self._baseline_taken_s <= 2.0 * self._since_measurement_s
        return fresh[:NUM_JOINTS] & fresh[NUM_JOINTS:]

    def _measure_hinge_force(
        self,
        force: np.ndarray,
        rate: np.ndarray,
        baseline_rate: np.ndarray,
        baseline_s: float | np.ndarray,
        usable: np.ndarray,
    ) -> None:
        """Fuse the specific force at each hinge, (24, 3) IMU force and rate rows, parent then child.

        The force common to both segments is the IMU's minus the rotation-induced acceleration of
        its lever arm r, w' x r + w (w . r) - r |w|^2, taken straight onto the two rows needed (the
        hinge plane and the hinge axis); w' is the rate's change since ``baseline_rate``, taken
        ``baseline_s`` ago (one time for all rows, or (24,))."""
        if self._tilts is not None:
            self._learn_tilts(rate, usable)
        lever = self._lever_m
        along = np.einsum("ij,ij->i", rate, lever)[:, None]
        spin = np.einsum("ij,ij->i", rate, rate)[:, None]
        inverse = 1.0 / np.maximum(baseline_s, 1e-6)
        per_row = inverse if np.ndim(inverse) == 0 else inverse[:, None]
        # [f - w (w . r) + r |w|^2, -w'] against the rows [R, R [r]x]: R (f - w' x r - ...).
        force_and_turn = np.concatenate((force - along * rate + spin * lever, (baseline_rate - rate) * per_row), axis=1)
        projected = np.einsum("ikb,ib->ik", self._rows, force_and_turn)
        inverse_sq = inverse * inverse
        force_var = self.settings.accel_noise_m_s2**2 + self._turn_var * inverse_sq  # per IMU and axis
        plane, force_y = projected[:, 0], projected[:, 1].real
        n = NUM_JOINTS
        pair_var = force_var[:n] + force_var[n:]
        axis_disagreement = force_y[n:] - force_y[:n]
        axis_disagreement *= axis_disagreement
        plane = plane - self._force_bias if self._learns_force_bias else plane
        rho = np.abs(plane)
        if self._learns_force_bias:
            self._learn_force_bias(
                plane=plane,
                rho=rho,
                force_var=force_var,
                turn_var=self.settings.gyro_noise_rad_s**2 * 2.0 * inverse_sq,
                pair_var=pair_var,
                axis_disagreement=axis_disagreement,
                usable=usable & self._still_joints(),
            )
        self._measure(
            plane=plane,
            rho=rho,
            force_var=force_var,
            pair_var=pair_var,
            axis_disagreement=axis_disagreement,
            usable=usable,
            period_s=self._since_measurement_s,
        )
        self._since_measurement_s = 0.0
        self._angle_measured_rad = self.angle_rad

    def _learn_tilts(self, rate: np.ndarray, usable: np.ndarray) -> None:
        """Refine the hinge axes' tilts from the rates (24, 3) of the joints ``usable`` (12,), and
        project on the frames they turn once they have moved (``axis_tilt``)."""
        if not self._tilts.due(self._since_measurement_s):
            return
        plane_rate = np.einsum("ib,ib->i", self._plane_row, rate)
        axis_rate = np.einsum("ib,ib->i", self._axis_row, rate)
        if self._tilts.learn(plane_rate, axis_rate, usable):
            self._set_frames(self._tilts.frames())

    def _still_joints(self) -> np.ndarray:
        """Joints (12,) that, with every joint they hang from, turn slower than ``still_rate_rad_s``:
        the mean rate since the last measurement (the gyros integrated, not one noisy sample),
        averaged over ``_STILL_AVERAGE_S``. Only they learn accelerometer biases: a moving finger's
        lever-arm term is known only as well as gyro differences resolve its accelerations, and
        what they miss of a valve's jolt (tenths of a m/s^2) is larger than the biases themselves."""
        period_s = self._since_measurement_s
        mean_rate = (self.angle_rad - self._angle_measured_rad) / max(period_s, 1e-9)
        decay = math.exp(-period_s / _STILL_AVERAGE_S)
        self._mean_rate_rad_s = decay * self._mean_rate_rad_s + (1.0 - decay) * mean_rate
        moving = np.abs(self._mean_rate_rad_s) > self.settings.still_rate_rad_s
        return ~(self._hangs_from @ moving)

    def _learn_force_bias(
        self,
        *,
        plane: np.ndarray,
        rho: np.ndarray,
        force_var: np.ndarray,
        turn_var: float | np.ndarray,
        pair_var: np.ndarray,
        axis_disagreement: np.ndarray,
        usable: np.ndarray,
    ) -> None:
        """One recursive-least-squares step on each joint's two in-plane accelerometer biases.

        ``plane`` (24,) are the in-plane forces with the current biases removed, ``rho`` their
        magnitudes, ``force_var`` their noise per axis and ``turn_var`` the variance of the angular
        acceleration's noise per axis. The residual is the difference of the two magnitudes (zero
        for the true biases), less what noise across each force's direction adds to its magnitude
        on average (``var / 2 rho``);
        its slope in a bias is minus (parent) or plus (child) the unit vector of that IMU's force.
        Disagreement along the hinge axis (squared, ``axis_disagreement``), which no bias in the
        plane explains, is evidence of accelerations the lever-arm model misses and inflates the
        residual's variance as it does the angle's. A residual beyond ``gate_sigma`` (a glitch, a
        knock) is not learnt from, as an angle beyond it is not fused, and neither is a measurement
        whose lever-arm noise swamps the accelerometers' (``_QUIET_NOISE_RATIO``)."""
        walk = self._since_measurement_s * self._bias_walk
        learnable = usable & (pair_var <= _QUIET_NOISE_RATIO * self._accel_pair_var)
        if not learnable.any():
            self._force_bias_cov = self._force_bias_cov + walk
            return
        n = NUM_JOINTS
        safe_rho = np.maximum(rho, 1e-9)
        unit = plane / safe_rho
        across = (unit * self._lever_in_plane_conj).imag  # the lever along the direction across the force
        across_var = force_var - turn_var * across * across
        lengthened = rho - 0.5 * across_var / safe_rho
        residual = lengthened[:n] - lengthened[n:]
        slope = np.multiply(unit.reshape(2, n).T, self._bias_slope_sign, out=self._bias_slope)
        slope = slope.view(np.float64)  # (12, 4): parent real, imaginary, child real, imaginary
        cov = self._force_bias_cov
        cov_slope = np.matmul(cov, slope[:, :, None])[:, :, 0]
        excess = np.maximum(axis_disagreement - 2.0 * pair_var, 0.0)
        variance = (slope * cov_slope).sum(axis=1) + pair_var + self.settings.dynamic_noise_gain * excess
        learnt = learnable & (residual * residual <= self.settings.gate_sigma**2 * variance)
        gain = cov_slope * (learnt / variance)[:, None]
        step = (gain * -residual[:, None]).view(complex)  # (12, 2): the parent's and the child's
        self._force_bias = self._force_bias + step.T.ravel()
        self._force_bias_cov = cov - gain[:, :, None] * cov_slope[:, None, :] + walk

    def _predict_clean(self, gyro_rate: np.ndarray, dt_s: np.ndarray, total_s: float) -> None:
        """n prediction steps with every rate known, (n, 12) joint rates: :meth:`_predict` in closed form.

        The shears F_k = [[1, -dt_k], [0, 1]] compose to [[1, -T], [0, 1]]; each step's noise
        diag(2 sigma_g^2 dt_k^2, q dt_k) is sheared by the time S_k still to come."""
        s = self.settings
        remaining_s = total_s - np.cumsum(dt_s)
        drift = s.bias_drift_rad_s_per_sqrt_s**2
        self.angle_rad = self.angle_rad + dt_s @ gyro_rate - self.bias_rad_s * total_s
        p_ab, p_bb = self._p_ab, self._p_bb
        self._p_aa = (
            self._p_aa
            - 2.0 * total_s * p_ab
            + total_s**2 * p_bb
            + 2.0 * s.gyro_noise_rad_s**2 * float(dt_s @ dt_s)
            + drift * float(dt_s @ remaining_s**2)
        )
        self._p_ab = p_ab - total_s * p_bb - drift * float(dt_s @ remaining_s)
        self._p_bb = p_bb + drift * total_s
        self.velocity_rad_s = gyro_rate[-1] - self.bias_rad_s
        self.rate_known = self._measurable
        self._outage_s[:] = 0.0

    def _hold_parents(self, sample: np.ndarray, gyro_ok: np.ndarray, dt_s: float) -> np.ndarray:
        """Stand each missing gyro sample of ``sample`` (13, 6; in place) in with the IMU's last one
        for up to ``gyro_hold_s``, for the joints it is the parent of, and correct those joints'
        angles when it reports again (the module docstring). Returns whose rates are known, (12,)."""
        since_s = np.where(gyro_ok, 0.0, self._since_gyro_s + dt_s)
        back = gyro_ok & (self._since_gyro_s > 0.0)
        pending = back[self._parent_imu] & (self._held_moment_s2 > 0.0)
        if pending.any():
            # The held samples against a straight line from the last sample to this one.
            slope = (sample[:, 3:] - self._last_gyro) / (self._since_gyro_s + dt_s)[:, None]
            turn = np.einsum("ib,ib->i", self._axis_row[:NUM_JOINTS], slope[self._parent_imu]) * self._held_moment_s2
            self.angle_rad = self.angle_rad - np.where(pending, turn, 0.0)
            self._held_moment_s2 = np.where(pending, 0.0, self._held_moment_s2)
        held = ~gyro_ok & self._present & (since_s <= self.settings.gyro_hold_s)
        sample[held, 3:] = self._last_gyro[held]
        self._last_gyro = np.where(gyro_ok[:, None], sample[:, 3:], self._last_gyro)
        self._since_gyro_s = since_s
        rate_known = (gyro_ok | held)[self._parent_imu] & gyro_ok[self._child_imu]
        uses = rate_known & held[self._parent_imu]
        self._held_moment_s2 = self._held_moment_s2 + np.where(uses, since_s[self._parent_imu] * dt_s, 0.0)
        self._holding = bool(self._held_moment_s2.any())
        return rate_known

    def _predict(self, gyro_rate: np.ndarray, rate_known: np.ndarray, dt_s: float) -> None:
        """angle += (r - b) dt, and the covariance through F = [[1, -dt], [0, 1]]."""
        s = self.settings
        rate = gyro_rate - self.bias_rad_s
        if rate_known is self._measurable and not self._in_outage:
            rate_var, bias_dt = 2.0 * s.gyro_noise_rad_s**2 * dt_s**2, dt_s
        else:
            # A missing gyro sample: coast on the last rate, fading so an outage ends in a hold. When
            # the rate is back, the outage is redone as a straight line from the rate before it to
            # this one: a joint that started or stopped moving in a gap has mostly accelerated.
            ended = rate_known & (self._outage_s > 0.0) & (self._outage_s <= s.coast_time_s)
            if ended.any():
                line = 0.5 * self._outage_s * (self._rate_before + rate) - self._coasted_rad
                self.angle_rad = self.angle_rad + np.where(ended, line, 0.0)
            starting = ~rate_known & (self._outage_s == 0.0)
            self._rate_before = np.where(starting, self.velocity_rad_s, self._rate_before)
            coast = self.velocity_rad_s * np.exp(-dt_s / s.coast_time_s)
            rate = np.where(rate_known, rate, coast)
            self._coasted_rad = np.where(rate_known, 0.0, self._coasted_rad + coast * dt_s)
            self._outage_s = np.where(rate_known, 0.0, self._outage_s + dt_s)
            self._in_outage = bool((self._measurable & ~rate_known).any())
            unknown_std = np.minimum(s.joint_accel_std_rad_s2 * self._outage_s, s.max_joint_rate_rad_s)
            rate_var = np.where(rate_known, 2.0 * s.gyro_noise_rad_s**2, unknown_std**2) * dt_s**2
            bias_dt = np.where(rate_known, dt_s, 0.0)
        self.angle_rad = self.angle_rad + rate * dt_s
        self._p_aa = self._p_aa - 2.0 * bias_dt * self._p_ab + bias_dt**2 * self._p_bb + rate_var
        self._p_ab = self._p_ab - bias_dt * self._p_bb
        self._p_bb = self._p_bb + s.bias_drift_rad_s_per_sqrt_s**2 * dt_s
        self.velocity_rad_s = rate
        self.rate_known = rate_known

    def _measure(
        self,
        *,
        plane: np.ndarray,
        rho: np.ndarray,
        force_var: np.ndarray,
        pair_var: np.ndarray,
        axis_disagreement: np.ndarray,
        usable: np.ndarray,
        period_s: float,
    ) -> None:
        """Fuse the common specific force's in-plane direction, parent minus child.

        ``plane`` (24,) holds each IMU's in-plane force as ``rho e^{i psi}`` (magnitudes ``rho``),
        ``force_var`` (24,) its noise per axis and ``pair_var`` (12,) the two IMUs' sum;
        ``axis_disagreement`` (12,) is the squared difference of their forces along the hinge. The
        complex product gives the innovation already wrapped to (-pi, pi]."""
        s = self.settings
        parent, child = plane[:NUM_JOINTS], plane[NUM_JOINTS:]
        innovation = np.angle(parent * child.conj() * np.exp(-1j * self.angle_rad))
        inverse_rho_sq = 1.0 / np.maximum(rho * rho, 1e-12)
        disagreement = axis_disagreement + (rho[NUM_JOINTS:] - rho[:NUM_JOINTS]) ** 2
        noise_var = (
            force_var[:NUM_JOINTS] * inverse_rho_sq[:NUM_JOINTS]
            + force_var[NUM_JOINTS:] * inverse_rho_sq[NUM_JOINTS:]
            + (
                s.dynamic_noise_gain  # the disagreement relative to the weaker in-plane force
                * np.maximum(disagreement - 2.0 * pair_var, 0.0)
                * np.maximum(inverse_rho_sq[:NUM_JOINTS], inverse_rho_sq[NUM_JOINTS:])
            )
        )
        p_aa, p_ab = self._p_aa, self._p_ab
        variance = p_aa + noise_var
        usable = usable & (np.minimum(rho[:NUM_JOINTS], rho[NUM_JOINTS:]) >= _MIN_IN_PLANE_M_S2)
        # Gate outliers, except while an angle is still unknown (its first measurement decides).
        gated = (innovation * innovation > s.gate_sigma**2 * variance) & (p_aa < 0.25)
        fuse = usable & ~gated
        weight = fuse / variance  # 0 where nothing is fused
        gain_a, gain_b = p_aa * weight, p_ab * weight
        self.angle_rad = self.angle_rad + gain_a * innovation
        self.bias_rad_s = self.bias_rad_s + gain_b * innovation
        self._p_aa = (1.0 - gain_a) * p_aa
        self._p_ab = (1.0 - gain_a) * p_ab
        self._p_bb = self._p_bb - gain_b * p_ab
        self.gravity_used, self.rejected = fuse, usable & gated
        # A joint that has rejected every measurement for a while has lost track (a wrong first
        # lock, a knock): forget its angle so the next measurement re-acquires it.
        self._rejecting_s = np.where(self.rejected, self._rejecting_s + period_s, 0.0)
        lost = self._rejecting_s > s.reacquire_after_s
        if lost.any():
            self._p_aa = np.where(lost, s.initial_angle_std_rad**2, self._p_aa)
            self._p_ab = np.where(lost, 0.0, self._p_ab)
            self._rejecting_s = np.where(lost, 0.0, self._rejecting_s)
            self.reacquisitions += lost
        self._noise_var = noise_var
