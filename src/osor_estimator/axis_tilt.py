"""Each hinge's axis in its two chips, learnt online from their gyros.

A chip mounted a few degrees off its configured rotation tilts the axis the hinge filter projects
on. The joint rate then picks up a share of the rates perpendicular to the hinge (the palm
turning, a tilted chip's view of its own finger's flexion), and the hinge plane, in which the
angle is measured, takes in a share of the force along the axis. Both are observable from the
gyros alone (Seel et al. 2012, as ``calibration`` fits them offline): a hinge adds rotation only
about its axis, so the parts of the two chips' rates perpendicular to it have equal magnitude,
``|w_p x j_p| = |w_c x j_c|``, at every instant.

Each joint keeps four small rotations, its parent chip's frame turned about the joint frame's x and
z and its child chip's about the child segment frame's x and z, with the two chips' gyro biases
across the hinge (``AxisTilts``). An extended-Kalman step on the two magnitudes' difference, at
most every ``_LEARN_EVERY_S``, refines them. A rotation about the hinge itself (a twist) changes
neither magnitude: it is a constant offset of the joint angle, and only a reference of known
angles reveals it (``osor calibrate``).
"""

from __future__ import annotations

import numpy as np

from osor_kinematics import quaternion as quat
from osor_kinematics.rotations import rot_y
from osor_msgs_py.layout import NUM_JOINTS

#: Samples whose perpendicular rate is below this (rad/s), or within a few gyro noise sigmas of
#: zero, carry no tilt information: the magnitude of a small vector is dominated by its noise.
_MIN_PERPENDICULAR_RATE_RAD_S = 0.05
_MIN_PERPENDICULAR_SIGMAS = 3.0
#: How many times a 1-sigma tilt's effect a perpendicular rate must be to be learnt from.
_LINEAR_RATIO = 2.0
#: The tilts are learnt from one sample per this period (s) at most: they do not change, and a
#: 1-kHz gyro's samples would cost five times as much for little more than their noise.
_LEARN_EVERY_S = 0.01
#: The frames follow the estimate once it has moved this far (rad) from the tilts they were built
#: with: rebuilding them on every step would cost as much as the step (a 2-mrad tilt moves a joint
#: rate by 0.1 deg/s per rad/s turned across the hinge).
_APPLY_STEP_RAD = 2e-3
#: A tilt's random walk (rad/sqrt(s)): the chips do not move in the print, but a covariance that
#: shrinks for an hour stops the estimate from following anything.
_TILT_WALK_RAD_PER_SQRT_S = 1e-5


def _small_rotations(tilt_rad: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations by the rotation vectors ``(x, 0, z)`` of ``tilt_rad`` (n, 2)."""
    vector = np.zeros((len(tilt_rad), 3))
    vector[:, 0], vector[:, 2] = tilt_rad[:, 0], tilt_rad[:, 1]
    return quat.to_matrix(quat.from_rotation_vector(vector))


def tilt_and_twist(error: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split frame errors (n, 3, 3), each ``true @ configured^T`` of one side of a joint, into what
    the gyros reveal and what they cannot: ``error = rot_y(twist) @ tilt``, the tilt as its small
    rotation vector's x and z parts (n, 2; what :class:`AxisTilts` learns), the twist about the
    hinge (n,) in radians (a constant angle offset)."""
    twist = np.arctan2(error[:, 0, 2] - error[:, 2, 0], error[:, 0, 0] + error[:, 2, 2])
    swing = rot_y(-twist) @ error
    tilt = np.stack([swing[:, 2, 1] - swing[:, 1, 2], swing[:, 1, 0] - swing[:, 0, 1]], axis=1) / 2.0
    return tilt, twist


class AxisTilts:
    """The tilts of the 12 joints' hinge axes in their chips, and the frames they turn.

    ``nominal`` (24, 3, 3) are the configured frames, rows 0..11 each joint's parent (joint frame
    from parent sensor) and 12..23 its child (child segment frame from child sensor);
    ``tilt_std_rad`` is the prior on each tilt and ``gyro_bias_std_rad_s`` on each gyro bias (1
    sigma per axis), ``bias_drift_rad_s_per_sqrt_s`` the biases' random walk, ``gyro_noise_rad_s``
    the per-sample gyro noise and ``gate_sigma`` where a residual counts as an outlier.

    A gyro bias across the hinge shifts a perpendicular rate's magnitude as a tilt does, and at
    the slow rates along the axis of a palm that turns it would be taken for a tilt of degrees:
    so each joint also estimates the two chips' biases across its hinge (the x and z components,
    in the frames of its tilts). They tell apart because a tilt's effect scales with the rate
    along the axis and a bias's does not.
    """

    def __init__(
        self,
        nominal: np.ndarray,
        *,
        tilt_std_rad: float,
        gyro_bias_std_rad_s: float,
        bias_drift_rad_s_per_sqrt_s: float,
        gyro_noise_rad_s: float,
        gate_sigma: float,
    ) -> None:
        self._nominal = np.array(nominal, dtype=float)
        # Per joint: tilts (parent x, parent z, child x, child z), then gyro biases in the same order.
        self._state = np.zeros((NUM_JOINTS, 8))
        prior = np.array([tilt_std_rad**2] * 4 + [gyro_bias_std_rad_s**2] * 4)
        self._cov = np.tile(np.diag(prior), (NUM_JOINTS, 1, 1))
        self._walk = np.diag([_TILT_WALK_RAD_PER_SQRT_S**2] * 4 + [bias_drift_rad_s_per_sqrt_s**2] * 4)
        self._applied_offset = np.zeros((NUM_JOINTS, 8))  # the tilts the current frames were built with
        self._side_sign = np.repeat([1.0, -1.0], NUM_JOINTS)  # parent rows add to the residual, child rows take off
        self._since_learnt_s = 0.0
        self._residual_var = 2.0 * gyro_noise_rad_s**2  # one perpendicular component's noise per chip
        self._min_rate_rad_s = max(_MIN_PERPENDICULAR_RATE_RAD_S, _MIN_PERPENDICULAR_SIGMAS * gyro_noise_rad_s)
        self._gate_sq = gate_sigma**2
        self._jacobian = np.empty((NUM_JOINTS, 8))

    @property
    def tilt_rad(self) -> np.ndarray:
        """(12, 4) each joint's tilts (rad): parent about x, parent about z, child about x, child about z."""
        return self._state[:, :4]

    def frames(self) -> np.ndarray:
        """(24, 3, 3) the configured frames turned by the tilts, which they are built with from now on."""
        self._applied_offset[:, :4] = self.tilt_rad
        turn = _small_rotations(np.concatenate([self._state[:, :2], self._state[:, 2:4]]))
        return turn @ self._nominal

    def due(self, period_s: float) -> bool:
        """Whether a step is due, ``period_s`` after the last call: one every ``_LEARN_EVERY_S``
        at most, so that a caller projects the rates only for the samples that are learnt from."""
        self._since_learnt_s += period_s
        return self._since_learnt_s >= _LEARN_EVERY_S

    def learn(self, plane_rate: np.ndarray, axis_rate: np.ndarray, usable: np.ndarray) -> bool:
        """One step (when :meth:`due`) from both chips' rates in the current frames: ``plane_rate``
        (24,) complex, ``x - i z`` (its magnitude is the perpendicular rate), ``axis_rate`` (24,)
        along the hinge, for the joints ``usable`` (12,). Returns whether the estimate has moved far
        enough from the frames' tilts for :meth:`frames` to be rebuilt."""
        self._cov = self._cov + self._since_learnt_s * self._walk
        self._since_learnt_s = 0.0
        magnitude = np.abs(plane_rate)
        parent, child = magnitude[:NUM_JOINTS], magnitude[NUM_JOINTS:]
        # The magnitude is linear in the tilts only while a 1-sigma tilt moves the perpendicular
        # rate (by the rate along the axis times the tilt) by much less than its length.
        tilt_var = np.diagonal(self._cov, axis1=1, axis2=2)[:, :4].reshape(NUM_JOINTS, 2, 2).max(axis=2)
        linear = magnitude > _LINEAR_RATIO * np.abs(axis_rate) * np.sqrt(tilt_var.T.ravel())
        learnable = usable & (np.minimum(parent, child) > self._min_rate_rad_s) & linear[:NUM_JOINTS]
        learnable &= linear[NUM_JOINTS:]
        if not learnable.any():
            return False
        # With u_x - i u_z = plane_rate: d|u_perp| / d(tilt about x, z) = u_y (u_z, -u_x) / |u_perp|,
        # and d|u_perp| / d(bias along x, z) = (u_x, u_z) / |u_perp|; the child's with a minus.
        unit = plane_rate / np.maximum(magnitude, 1e-12)
        sign = self._side_sign
        jacobian = self._jacobian
        jacobian[:, [0, 2]] = (-sign * axis_rate * unit.imag).reshape(2, NUM_JOINTS).T
        jacobian[:, [1, 3]] = (-sign * axis_rate * unit.real).reshape(2, NUM_JOINTS).T
        jacobian[:, [4, 6]] = (sign * unit.real).reshape(2, NUM_JOINTS).T
        jacobian[:, [5, 7]] = (-sign * unit.imag).reshape(2, NUM_JOINTS).T
        # The residual at the estimate, linearised about the tilts the frames were built with (the
        # biases are not taken off the rates: their whole estimate is the offset).
        offset = self._state - self._applied_offset
        predicted = parent - child + np.einsum("jk,jk->j", jacobian, offset)
        cov_jacobian = np.matmul(self._cov, jacobian[:, :, None])[:, :, 0]
        variance = np.einsum("jk,jk->j", jacobian, cov_jacobian) + self._residual_var
        learnt = learnable & (predicted * predicted <= self._gate_sq * variance)
        gain = cov_jacobian * (learnt / variance)[:, None]
        self._state = self._state - gain * predicted[:, None]
        self._cov = self._cov - gain[:, :, None] * cov_jacobian[:, None, :]
        return bool(np.abs(offset[:, :4] - gain[:, :4] * predicted[:, None]).max() > _APPLY_STEP_RAD)
