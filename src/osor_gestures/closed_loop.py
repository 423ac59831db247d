"""Closed-loop trim of a gesture's pressures from the measured joint angles (pure, no rclpy).

The open-loop plan inverts the nominal AOB model; a real print differs from it (modulus, rest angle,
hysteresis), by several degrees per joint. The trim integrates each targeted joint's angle error
into an *angle offset* and sends the plan's pressures moved along the inverse's local slope,
``p = p_plan + J (offset)``, with ``J = dp/dq`` (block-diagonal: a finger's distal line also feeds
its proximal segment). The slope comes from the plan, so a tick costs a 12 x 12 product, not an
inverse solve.

Safety and honesty of the loop:

* **Anti-windup**: a joint whose chamber sits at a pressure limit does not integrate further in the
  direction that limit blocks, and the offset is bounded by ``max_offset_rad``.
* **Invalid joints** (NaN angle: an IMU failed or the estimate is too uncertain): nothing is
  integrated from a value that is not a measurement. A short gap (a stale burst) keeps the offset
  where it was, so the pressure does not jump back and forth; a joint unmeasured for
  ``open_loop_after_s`` goes open loop, its offset dropped.
* **Deadband**: a joint that came within ``rest_within_rad`` of its target integrates no further
  until its error, averaged over ``wake_average_s``, is ``wake_beyond_rad`` off again. A reached
  gesture so holds still pressures instead of chasing the estimate's noise, and the controller
  can go idle (docs/scenes.md) while the gesture is held. The average is over time, not samples,
  so the hold stays still whatever the telemetry rate: at the controller's idle rate each joint
  angle rests on fewer measurements, and its estimate jitters more than at the full rate.
* **Contact and stall**: a joint that stops short of its target while its pressure rises (from
  some step at least ``stall_window_s`` ago, within the last ``stall_memory_s``, the angle moved
  less than ``stall_response`` of what that pressure rise moves a free joint) is held where it is:
  an object is in the way, and pressing harder only raises the contact force. Every such step is a
  candidate start, so a finger that was still closing on the object ``stall_window_s`` ago and whose
  pressure has since reached its limit, or a node that skipped steps while short of CPU, still
  shows the rise the joint stood still through.
"""

from __future__ import annotations

import functools
from collections import deque
from dataclasses import dataclass

import numpy as np

from osor_msgs_py.layout import NUM_JOINTS

from .planner import PressurePlan


@dataclass(frozen=True)
class ClosedLoopSettings:
    """Gains and limits of the trim (SI units)."""

    gain_per_s: float = 6.0  # integral gain on the angle error: the trim's time constant is 1/gain
    max_offset_rad: float = np.deg2rad(25.0)  # the most the trim moves a target, either way
    max_offset_rate_rad_s: float = np.deg2rad(60.0)  # rate limit of the offset
    open_loop_after_s: float = 0.5  # a joint unmeasured this long drops its trim (open loop)
    tracking_band_pa: float = 3000.0  # integrate only once the chamber is this close to its command
    rest_within_rad: float = np.deg2rad(0.25)  # a joint this close to its target rests (integrates no more)
    wake_beyond_rad: float = np.deg2rad(1.0)  # ... until its averaged error is this large (under the
    # settle tolerance: a held gesture stays reached)
    wake_average_s: float = 0.5  # time constant of that average
    stall_window_s: float = 0.4  # how long a pushed joint may stand still before it counts as held
    stall_memory_s: float = 1.5  # how far back a stall's start may lie
    stall_push_rad: float = np.deg2rad(4.0)  # a pressure rise worth this much angle counts as pushing
    stall_response: float = 0.2  # fraction of that angle the joint must follow to count as free
    stall_min_error_rad: float = np.deg2rad(3.0)  # closer than this is hysteresis at a reversal, not contact


@dataclass(frozen=True)
class TrimStep:
    """One tick of the loop: the pressures to send and each joint's state."""

    pressure_pa: np.ndarray  # (12,)
    error_rad: np.ndarray  # (12,) target - measured; NaN where not measured or not targeted
    held: np.ndarray  # (12,) bool: stalled against something, trim frozen
    saturated: np.ndarray  # (12,) bool: the chamber is at a pressure limit


class PressureTrim:
    """Integral action in the angle domain around one gesture's plan."""

    def __init__(self, plan: PressurePlan, limits_pa: tuple[float, float], settings: ClosedLoopSettings) -> None:
        self._planned_pa = plan.pressure_pa
        self._slope = plan.slope_pa_per_rad  # (12 chambers, 12 joints)
        self._target_rad = plan.target_rad
        self._active = plan.active
        self._limits_pa = limits_pa
        self._settings = settings
        self.offset_rad = np.zeros(NUM_JOINTS)
        self.held = np.zeros(NUM_JOINTS, dtype=bool)
        self._resting = np.zeros(NUM_JOINTS, dtype=bool)  # within the deadband: not integrating
        self._average_error_rad = np.full(NUM_JOINTS, np.nan)  # over wake_average_s; NaN: not measured yet
        self._history: deque[tuple[float, np.ndarray, np.ndarray]] = deque()  # (time, pressure, angle)
        self._last_time_s: float | None = None
        self._measured_s = np.full(NUM_JOINTS, np.inf)  # when each joint was last measured (none yet)
        self._at_max = np.zeros(NUM_JOINTS, dtype=bool)
        self._at_min = np.zeros(NUM_JOINTS, dtype=bool)
        self._sent_pa = self.pressures()

    @functools.cached_property
    def _angle_per_pa(self) -> np.ndarray:
        """(12 joints, 12 chambers): computed at the first trimmed step, off a call's first command."""
        return np.linalg.pinv(self._slope)

    def pressures(self) -> np.ndarray:
        """The plan moved by the current offset, within the limits."""
        return np.clip(self._planned_pa + self._slope @ self.offset_rad, *self._limits_pa)

    def step(self, time_s: float, measured_rad: np.ndarray, pressure_pa: np.ndarray) -> TrimStep:
        """Integrate the error measured at ``time_s`` and return the pressures to send.

        A joint integrates only while its chamber's measured ``pressure_pa`` is within
        ``tracking_band_pa`` of what was sent: until the pneumatics have caught up, the error is
        the fill still under way, not a model error (integrating it would wind the trim up)."""
        settings = self._settings
        dt_s = 0.0 if self._last_time_s is None else max(0.0, time_s - self._last_time_s)
        self._last_time_s = time_s
        measured = np.asarray(measured_rad, dtype=np.float64)
        valid = self._active & np.isfinite(measured)
        error = np.where(valid, self._target_rad - np.where(valid, measured, 0.0), np.nan)
        direction = np.sign(np.diag(self._slope))  # pressure change per angle change, per joint
        push = np.where(valid, error, 0.0) * direction
        blocked = (self._at_max & (push > 0)) | (self._at_min & (push < 0))
        pressure = np.asarray(pressure_pa, dtype=np.float64)
        tracking = np.abs(pressure - self._sent_pa) <= settings.tracking_band_pa
        self._update_resting(dt_s, error, valid, tracking)
        integrate = valid & tracking & ~blocked & ~self.held & ~self._resting
        change = settings.gain_per_s * dt_s * np.where(integrate, error, 0.0)
        limit = settings.max_offset_rate_rad_s * dt_s
        bound = settings.max_offset_rad
        self.offset_rad = np.clip(self.offset_rad + np.clip(change, -limit, limit), -bound, bound)
        self._measured_s[valid] = time_s
        self._measured_s[np.isinf(self._measured_s)] = time_s  # the first step starts every clock
        lost = time_s - self._measured_s >= settings.open_loop_after_s
        self.offset_rad[lost] = 0.0  # open loop where nothing has been measured for a while
        self.held &= ~lost
        self._detect_stall(time_s, measured, pressure, valid, error)
        needed = self._planned_pa + self._slope @ self.offset_rad
        low, high = self._limits_pa
        self._at_max, self._at_min = needed >= high, needed <= low
        pressure = np.clip(needed, low, high)
        self._sent_pa = pressure
        return TrimStep(pressure, error, self.held.copy(), self._at_max | self._at_min)

    def _update_resting(self, dt_s: float, error_rad: np.ndarray, valid: np.ndarray, tracking: np.ndarray) -> None:
        """Average each joint's error with time constant ``wake_average_s``; a joint comes to rest
        once that average is within ``rest_within_rad`` with its chambers caught up (a joint passing
        through on its way, or still following a fill, does not), and wakes once it exceeds
        ``wake_beyond_rad``. An unmeasured joint keeps its average and its state."""
        settings = self._settings
        weight = -np.expm1(-dt_s / settings.wake_average_s)
        first = valid & np.isnan(self._average_error_rad)
        self._average_error_rad[first] = error_rad[first]
        averaged = self._average_error_rad + weight * (error_rad - self._average_error_rad)
        self._average_error_rad = np.where(valid, averaged, self._average_error_rad)
        distance = np.abs(self._average_error_rad)
        arriving = valid & tracking & (distance <= settings.rest_within_rad)
        self._resting = arriving | (self._resting & (distance <= settings.wake_beyond_rad))

    def _detect_stall(
        self, time_s: float, measured: np.ndarray, pressure_pa: np.ndarray, valid: np.ndarray, error: np.ndarray
    ) -> None:
        """Hold flexing joints whose pressures rose by ``stall_push_rad`` worth of angle (through the
        inverse's slope) since some remembered step at least ``stall_window_s`` old while the angle
        followed less than ``stall_response`` of that rise."""
        settings = self._settings
        history = self._history
        history.append((time_s, pressure_pa.copy(), measured.copy()))
        while time_s - history[0][0] > settings.stall_memory_s:
            history.popleft()
        starts = [step for step in history if time_s - step[0] >= settings.stall_window_s]
        if not starts:
            return
        old_pressure = np.stack([step[1] for step in starts])  # (starts, 12 chambers)
        old_angle = np.stack([step[2] for step in starts])  # (starts, 12 joints)
        expected = (pressure_pa - old_pressure) @ self._angle_per_pa.T  # (starts, 12 joints)
        with np.errstate(invalid="ignore"):  # flexing only: vacuum opens a finger away from what it holds
            pushed_still = (expected >= settings.stall_push_rad) & (
                measured - old_angle < settings.stall_response * expected
            )
        self.held |= valid & pushed_still.any(axis=0) & (error > settings.stall_min_error_rad)
