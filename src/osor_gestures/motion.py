"""One move to a gesture, from the call to its answer (pure, no rclpy; time is an argument).

A move ramps the pressure command to the plan (minimum jerk, ``duration_s``), then holds it, trimmed
by the closed loop if one is given. It is *settled* once every targeted, measured joint is within
``tolerance_rad`` of its target and slower than ``still_rad_s`` for ``settle_time_s`` (a joint held
against an object counts as settled where it stopped); a move not settled ``timeout_s`` after its
ramp ends has timed out. Only a move whose targeted joints are all measured can settle (a joint
whose IMU failed may be anywhere): with one missing it times out, not reached. Either way the move
keeps holding: the outcome is what the caller is told.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from osor_actuator.hysteresis import PlayHysteresis
from osor_msgs_py.layout import JOINT_NAMES

from .closed_loop import ClosedLoopSettings, PressureTrim
from .planner import PressurePlan, PressureRamp


def refused(name: str, reason: str) -> str:
    """The answer to a call that moved nothing, e.g. 'fist: nothing moved: e-stop engaged'."""
    return f"{name}{NOTHING_MOVED}{reason}"


#: What every refusal says, and only a refusal: a client tells "refused" from "moved, not reached".
NOTHING_MOVED = ": nothing moved: "


@dataclass(frozen=True)
class SettleSettings:
    """When a move counts as settled, and how long it may take."""

    tolerance_rad: float = np.deg2rad(1.5)
    still_rad_s: float = np.deg2rad(10.0)
    settle_time_s: float = 0.1
    timeout_s: float = 3.0


@dataclass(frozen=True)
class MoveOutcome:
    """How a move ended: reached or not, and its worst joint (angles in radians)."""

    gesture: str
    reached: bool
    elapsed_s: float
    worst_joint: str | None
    worst_error_rad: float
    rms_error_rad: float
    unmeasured: tuple[str, ...]
    held: tuple[str, ...]
    saturated: tuple[str, ...] = ()

    @property
    def verdict(self) -> str:
        """reached, grasped (reached with joints held by contact) or not reached."""
        return ("grasped" if self.held else "reached") if self.reached else "not reached"

    def summary(self) -> str:
        """e.g. 'fist: reached in 1.12 s, worst joint middle_distal 0.8 deg (RMS 0.4 deg)'; a move
        that settled with joints held by contact has "grasped" what holds them."""
        if self.worst_joint is None:
            text = f"{self.gesture}: {'done' if self.reached else 'no joint angle measured'} in {self.elapsed_s:.2f} s"
        else:
            text = (
                f"{self.gesture}: {self.verdict} in {self.elapsed_s:.2f} s, worst joint {self.worst_joint} "
                f"{np.rad2deg(self.worst_error_rad):.1f} deg (RMS {np.rad2deg(self.rms_error_rad):.1f} deg)"
            )
        if self.held:
            text += f"; held by contact: {', '.join(self.held)}"
        if self.saturated and not self.reached:
            text += f"; at a pressure limit: {', '.join(self.saturated)}"
        if self.unmeasured:
            text += f"; not measured, open loop: {', '.join(self.unmeasured)}"
        return text


class GestureMove:
    """Ramp to a plan, hold it (trimmed), and tell when it has settled."""

    def __init__(
        self,
        plan: PressurePlan,
        start_pa: np.ndarray,
        start_time_s: float,
        *,
        duration_s: float,
        limits_pa: tuple[float, float],
        closed_loop: ClosedLoopSettings | None,
        settle: SettleSettings,
        hysteresis: PlayHysteresis | None = None,
    ) -> None:
        """``hysteresis``: the print's operator at the present pressures. The plan's pressures are
        then the effective ones to reach: the command ends where the ramp's approach gives them."""
        if hysteresis is not None:
            plan = dataclasses.replace(plan, pressure_pa=hysteresis.input_for(plan.pressure_pa, *limits_pa))
        self.plan = plan
        self._start_time_s = start_time_s
        self._ramp = PressureRamp(np.asarray(start_pa, dtype=np.float64), plan.pressure_pa, start_time_s, duration_s)
        self._trim = None if closed_loop is None else PressureTrim(plan, limits_pa, closed_loop)
        self._settle = settle
        self._still_since_s: float | None = None
        self._saturated = np.zeros(len(JOINT_NAMES), dtype=bool)
        self._held = np.zeros(len(JOINT_NAMES), dtype=bool)
        self.outcome: MoveOutcome | None = None

    @property
    def held_joints(self) -> tuple[str, ...]:
        """The joints held by contact at the last step."""
        return tuple(JOINT_NAMES[i] for i in np.flatnonzero(self._held))

    @property
    def ramping_until_s(self) -> float:
        return self._ramp.start_time_s + self._ramp.duration_s

    def step(
        self,
        time_s: float,
        angle_rad: np.ndarray | None,
        velocity_rad_s: np.ndarray | None,
        pressure_pa: np.ndarray | None,
    ) -> np.ndarray:
        """The pressure command at ``time_s``, given the latest measurements (None: none yet)."""
        if not self._ramp.finished(time_s):
            return self._ramp.at(time_s)
        command = self.plan.pressure_pa
        held = self._saturated = np.zeros(len(JOINT_NAMES), dtype=bool)
        if self._trim is not None and angle_rad is not None and pressure_pa is not None:
            trimmed = self._trim.step(time_s, angle_rad, pressure_pa)
            command, held, self._saturated = trimmed.pressure_pa, trimmed.held, trimmed.saturated
        self._held = held
        if self.outcome is None:
            self._judge(time_s, angle_rad, velocity_rad_s, held)
        return command

    def _judge(
        self, time_s: float, angle_rad: np.ndarray | None, velocity_rad_s: np.ndarray | None, held: np.ndarray
    ) -> None:
        active = self.plan.active
        settle = self._settle
        timed_out = time_s >= self.ramping_until_s + settle.timeout_s
        if not active.any():
            self._finish(time_s, True, None, held)
            return
        if angle_rad is None or velocity_rad_s is None:
            if timed_out:
                self._finish(time_s, False, None, held)
            return
        measured = active & np.isfinite(angle_rad)
        error = np.abs(angle_rad - self.plan.target_rad)
        with np.errstate(invalid="ignore"):
            near = (error <= settle.tolerance_rad) | held
            still = np.abs(velocity_rad_s) <= settle.still_rad_s
        # A joint that is not measured may be anywhere: the move waits for it (an IMU that is
        # trusted again) until the timeout, and is then not reached.
        settled_now = bool(np.all(measured[active])) and bool(np.all((near & still)[active]))
        if settled_now:
            self._still_since_s = time_s if self._still_since_s is None else self._still_since_s
            if time_s - self._still_since_s >= settle.settle_time_s:
                self._finish(time_s, True, (angle_rad, measured), held)
            return
        self._still_since_s = None
        if timed_out:
            self._finish(time_s, False, (angle_rad, measured) if measured.any() else None, held)

    def _finish(
        self, time_s: float, reached: bool, measurement: tuple[np.ndarray, np.ndarray] | None, held: np.ndarray
    ) -> None:
        active = self.plan.active
        unmeasured, worst, worst_error, rms = (), None, 0.0, 0.0
        if measurement is not None:
            angle_rad, measured = measurement
            error = np.where(measured, np.abs(angle_rad - self.plan.target_rad), -1.0)
            worst_index = int(np.argmax(error))
            worst, worst_error = JOINT_NAMES[worst_index], float(error[worst_index])
            rms = float(np.sqrt(np.mean(error[measured] ** 2)))
            unmeasured = tuple(JOINT_NAMES[i] for i in np.flatnonzero(active & ~measured))
        elif active.any():
            unmeasured = tuple(JOINT_NAMES[i] for i in np.flatnonzero(active))
        self.outcome = MoveOutcome(
            self.plan.gesture,
            reached,
            time_s - self._start_time_s,
            worst,
            worst_error,
            rms,
            unmeasured,
            tuple(JOINT_NAMES[i] for i in np.flatnonzero(held & active)),
            tuple(JOINT_NAMES[i] for i in np.flatnonzero(self._saturated & active)),
        )


@dataclass(frozen=True)
class MoveStatus:
    """What the gesture node reports on /diagnostics: ``state`` is idle, moving, reached, grasped
    (settled with joints held by contact) or not reached; ``held``: the joints held now."""

    state: str
    message: str
    held: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return self.state != "not reached"


def move_status(move: GestureMove | None) -> MoveStatus:
    """The status of the node's current move (None: none since it started)."""
    if move is None:
        return MoveStatus("idle", "no gesture", ())
    if move.outcome is None:
        return MoveStatus("moving", f"moving to {move.plan.gesture}", move.held_joints)
    return MoveStatus(move.outcome.verdict, move.outcome.summary(), move.held_joints)
