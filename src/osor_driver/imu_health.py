"""Which IMU samples to fuse, which IMUs are faulty, and so which joint angles are measurements.

A sample is *accepted* when the controller flags it valid and it is physically plausible: not
saturated, its specific force under MAX_PLAUSIBLE_ACCEL_M_S2 and its rate under
MAX_PLAUSIBLE_RATE_RAD_S. An IMU is *faulty* while any of these holds, and for ``recover_after_s``
after the last time one did:

* **stale**: no accepted sample for ``stale_after_s`` (it stopped, or everything it sends is rejected);
* **implausible**: more than ``bad_fraction`` of its recent samples rejected. Garbage flagged valid
  is mostly absurd, and the few plausible-looking samples among it must not be fused either;
* **frozen**: the same raw counts on all six axes, frame after frame, for ``frozen_samples`` frames
  (each batch's last two frames are compared). A real sensor's noise changes its last bits every
  sample. IMUs that fuse on board are exempt: a still hand may well report the same quaternion twice.

A joint is *inconsistent* while its two IMUs disagree about what a hinge allows. Both checks are
relative, so a turning wrist, which both segments share, changes neither:

* the child's angular rate minus the parent's, seen in the child frame, has a component off the
  hinge axis (a hinge turns about its axis only);
* the specific force along the hinge axis differs. A rotation about the axis leaves that component
  alone, and the lever-arm accelerations of a turning hinge lie in its plane. This check is skipped
  for joints with an IMU that fuses on board, which reports gravity only.

Both residuals are averaged over ``consistency_time_s``, so that noise, a few degrees of mounting
error and fast hinge motion stay far below the thresholds. How large a fault's residuals are
depends on the pose (a chip turned about its segment's long axis shows only while gravity has a
part along the turned axes), so an inconsistent joint stays so until both residuals have stayed
below half their thresholds for ``recover_after_s``.

Faulty IMUs contribute nothing to the estimator. Their joints, inconsistent joints and joints whose
estimate is too uncertain (re-acquiring after a fault, or just connected) are published as unknown
(NaN) and named on /diagnostics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_estimator import JointFrames
from osor_msgs_py.layout import NUM_IMUS, NUM_JOINTS
from osor_protocol.messages import STANDARD_GRAVITY_M_S2

MAX_PLAUSIBLE_ACCEL_M_S2 = 4 * STANDARD_GRAVITY_M_S2  # a hand on a robot arm; beyond is a broken sample
MAX_PLAUSIBLE_RATE_RAD_S = 20.0  # ~1150 deg/s: beyond what the pneumatic joints (or a wrist) reach
SATURATED_COUNTS = 32767


@dataclass(frozen=True)
class ImuHealthSettings:
    stale_after_s: float = 0.05  # no accepted sample for this long: the IMU is faulty
    bad_fraction: float = 0.5  # more than this fraction of its recent samples rejected: faulty
    window_s: float = 0.1  # ... "recent": an average over this long
    frozen_samples: int = 25  # the same raw counts this many frames in a row: frozen
    recover_after_s: float = 0.5  # a faulty IMU is trusted again after this long without a fault
    consistency_time_s: float = 0.05  # averaging of the hinge residuals
    max_off_axis_rate_rad_s: float = 1.5  # a hinge turning off its axis by more than this: inconsistent
    max_axis_force_m_s2: float = 3.0  # two IMUs disagreeing on the force along the hinge axis: inconsistent
    max_angle_std_rad: float = np.deg2rad(5.0)  # a joint estimated less certainly than this is unknown


class ImuHealth:
    """The state behind the checks above, for the 13 IMUs and 12 joints, vectorised."""

    def __init__(
        self,
        frames: JointFrames,
        gravity_only_imus: np.ndarray | None = None,
        settings: ImuHealthSettings = ImuHealthSettings(),
        absent_imus: tuple[int, ...] = (),
    ) -> None:
        """``absent_imus``: not fitted; nothing they send is accepted, they are never reported
        faulty, and the joints that need them are never valid."""
        self.settings = settings
        self.present = np.ones(NUM_IMUS, dtype=bool)
        self.present[list(absent_imus)] = False
        self._measurable = self.present[frames.parent_imu] & self.present[frames.child_imu]
        # Rows 0..11 each joint's parent IMU, rows 12..23 its child (as the hinge filter stacks them):
        # the hinge plane as a complex row (x - i z) and the hinge axis (y), sensor to joint frame.
        self._parent_imu, self._child_imu = frames.parent_imu, frames.child_imu
        self._pair_imus = np.concatenate([frames.parent_imu, frames.child_imu])
        rotation = np.concatenate([frames.parent_from_sensor, frames.child_from_sensor])
        self._plane_rows = np.ascontiguousarray(rotation[:, 0, :] - 1j * rotation[:, 2, :])
        self._axis_rows = np.ascontiguousarray(rotation[:, 1, :])
        fused = np.zeros(NUM_IMUS, bool) if gravity_only_imus is None else np.asarray(gravity_only_imus, bool)
        self._frozen_checked = ~fused
        self._force_checked = ~(fused[frames.parent_imu] | fused[frames.child_imu])
        self._since_accepted_s = np.zeros(NUM_IMUS)
        self._rejected_fraction = np.zeros(NUM_IMUS)
        self._repeats = np.zeros(NUM_IMUS, dtype=np.int64)
        self._previous_raw: np.ndarray | None = None
        self._healthy_s = np.zeros(NUM_IMUS)
        self._rate_residual = np.zeros(NUM_JOINTS)
        self._force_residual = np.zeros(NUM_JOINTS)
        self._consistent_s = np.zeros(NUM_JOINTS)
        self.stale = np.zeros(NUM_IMUS, dtype=bool)
        self.implausible = np.zeros(NUM_IMUS, dtype=bool)
        self.frozen = np.zeros(NUM_IMUS, dtype=bool)
        self.faulty = np.zeros(NUM_IMUS, dtype=bool)  # any of the three, or recovering from one
        self.inconsistent = np.zeros(NUM_JOINTS, dtype=bool)
        self.invalid_samples = np.zeros(NUM_IMUS, dtype=np.int64)  # flagged invalid by the controller
        self.implausible_samples = np.zeros(NUM_IMUS, dtype=np.int64)  # flagged valid, physically absurd

    def screen(
        self,
        raw: np.ndarray,
        accel_m_s2: np.ndarray,
        gyro_rad_s: np.ndarray,
        flagged_valid: np.ndarray,
        dt_s: np.ndarray,
    ) -> np.ndarray:
        """The samples to fuse, (n, 13) bool, of a batch of n frames: raw counts (n, 13, 6), the same
        in SI (n, 13, 3) each, the controller's valid flags (n, 13) and the frame intervals (n,)."""
        plausible = (np.einsum("nij,nij->ni", accel_m_s2, accel_m_s2) < MAX_PLAUSIBLE_ACCEL_M_S2**2) & (
            np.einsum("nij,nij->ni", gyro_rad_s, gyro_rad_s) < MAX_PLAUSIBLE_RATE_RAD_S**2
        )
        if raw.max() >= SATURATED_COUNTS or raw.min() <= -SATURATED_COUNTS:  # rare: find the saturated samples
            saturated = ((raw >= SATURATED_COUNTS) | (raw <= -SATURATED_COUNTS)).any(axis=2)
            plausible &= ~(saturated & self._frozen_checked)  # a unit quaternion may well reach full scale
        flagged_valid = flagged_valid | ~self.present  # an absent IMU's silence is no fault ...
        accepted = flagged_valid & plausible
        clean = bool(accepted.all())
        if not clean:
            self.invalid_samples += (~flagged_valid).sum(axis=0)
            self.implausible_samples += (flagged_valid & ~plausible).sum(axis=0)
        self._track(raw, accepted, clean, dt_s)
        if self.faulty.any():
            accepted = accepted & ~self.faulty
        return accepted & self.present  # ... and nothing it sends is fused

    def _track(self, raw: np.ndarray, accepted: np.ndarray, clean: bool, dt_s: np.ndarray) -> None:
        previous = raw[-2] if len(raw) > 1 else self._previous_raw
        self._previous_raw = raw[-1]
        same = None if previous is None else (raw[-1] == previous).all(axis=1) & self.present
        if (
            clean
            and not (same is not None and same.any())
            and not self._rejected_fraction.any()
            and not self.faulty.any()
        ):
            # The usual batch: every sample accepted, nothing repeated, nothing failing or recovering.
            self._since_accepted_s[:] = 0.0
            if self._repeats.any():
                self._repeats[:] = 0
            return
        s = self.settings
        total_s = float(dt_s.sum())
        blend = min(1.0, total_s / s.window_s)
        if clean:
            self._since_accepted_s[:] = 0.0
            if self._rejected_fraction.any():
                self._rejected_fraction *= 1.0 - blend
        else:
            elapsed_s = np.cumsum(dt_s)
            last = np.where(accepted, np.arange(len(dt_s))[:, None], -1).max(axis=0)
            self._since_accepted_s = np.where(
                last >= 0, total_s - elapsed_s[np.maximum(last, 0)], self._since_accepted_s + total_s
            )
            self._rejected_fraction += ((~accepted).mean(axis=0) - self._rejected_fraction) * blend
        if same is not None:
            self._repeats = np.where(same & accepted[-1], self._repeats + len(raw), 0)
        self.stale = self._since_accepted_s > s.stale_after_s
        self.implausible = self._rejected_fraction > s.bad_fraction
        self.frozen = (self._repeats >= s.frozen_samples) & self._frozen_checked
        failing = (self.stale | self.implausible | self.frozen) & self.present
        if failing.any() or self.faulty.any():
            self._healthy_s = np.where(failing, 0.0, self._healthy_s + total_s)
            self.faulty = failing | (self.faulty & (self._healthy_s < s.recover_after_s))

    def check_hinges(
        self, accel_m_s2: np.ndarray, gyro_rad_s: np.ndarray, accepted: np.ndarray, angle_rad: np.ndarray, dt_s: float
    ) -> None:
        """Update the hinge residuals from one frame, (13, 3) each, (13,) accepted, ``dt_s`` since the
        last check, at the estimated angles (12,)."""
        s = self.settings
        pair = self._pair_imus
        usable = accepted[self._parent_imu] & accepted[self._child_imu]
        rate_plane = np.einsum("ib,ib->i", self._plane_rows, gyro_rad_s[pair])  # (24,) complex
        force_axis = np.einsum("ib,ib->i", self._axis_rows, accel_m_s2[pair])  # (24,)
        # The parent's in-plane rate turned into the child frame; what is left is off the hinge axis.
        off_axis = np.abs(rate_plane[NUM_JOINTS:] - rate_plane[:NUM_JOINTS] * np.exp(-1j * angle_rad))
        axis_force = np.abs(force_axis[NUM_JOINTS:] - force_axis[:NUM_JOINTS])
        if not self._force_checked.all():
            axis_force = np.where(self._force_checked, axis_force, 0.0)
        blend = min(1.0, dt_s / s.consistency_time_s)
        self._rate_residual = np.where(usable, self._rate_residual + (off_axis - self._rate_residual) * blend, 0.0)
        self._force_residual = np.where(usable, self._force_residual + (axis_force - self._force_residual) * blend, 0.0)
        rate_ratio = self._rate_residual / s.max_off_axis_rate_rad_s
        force_ratio = self._force_residual / s.max_axis_force_m_s2
        self._consistent_s = np.where((rate_ratio < 0.5) & (force_ratio < 0.5), self._consistent_s + dt_s, 0.0)
        over = (rate_ratio > 1.0) | (force_ratio > 1.0)
        self.inconsistent = over | (self.inconsistent & (self._consistent_s < s.recover_after_s))

    def joint_valid(self, angle_std_rad: np.ndarray) -> np.ndarray:
        """(12,) bool: joints whose angle is a measurement: both IMUs healthy, the hinge consistent,
        and the estimate certain to ``max_angle_std_rad``."""
        certain = (angle_std_rad < self.settings.max_angle_std_rad) & self._measurable
        if not (self.faulty.any() or self.inconsistent.any()):
            return certain
        return certain & ~(self.faulty[self._parent_imu] | self.faulty[self._child_imu]) & ~self.inconsistent
