"""From joint-angle targets to chamber pressures, and smooth transitions between pressure vectors.

The angle -> pressure map is the AOB model's closed-form coupled inverse (osor_actuator.HandModel,
or the same from tabulated slopes, osor_actuator.slopes.TabulatedInverse: a finger's two chambers
are solved together, since the distal line also feeds the proximal segment's ventilation chamber).
The plan also carries the inverse's local slope, which the closed loop (closed_loop.py) moves the
pressures along.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_actuator import HandModel, load_hand_model, load_hysteresis
from osor_actuator.calibration import load_actuator_calibration
from osor_actuator.hand import DISTAL
from osor_actuator.hysteresis import PlayHysteresis
from osor_actuator.slopes import TabulatedInverse
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, JOINT_NAMES

from .library import Gesture

VENTED_BELOW_PA = 500.0  # a chamber planned within this of 0 Pa is vented
SLOPE_STEP_RAD = np.deg2rad(0.5)  # finite-difference step of the inverse's slope


def planning_model(calibration_file: Path | None = None) -> tuple[HandModel, PlayHysteresis]:
    """The model and hysteresis operator the moves come from: the nominal design's, or those of the
    print ``calibration_file`` was fitted to (ConfigError naming the file and key if it is not a
    valid calibration)."""
    calibration = None if calibration_file is None else load_actuator_calibration(calibration_file)
    return load_hand_model(calibration=calibration), load_hysteresis(calibration=calibration)


@dataclass(frozen=True)
class PressurePlan:
    """Pressures for a gesture and the joints whose chambers would need more than the limits allow."""

    gesture: str
    pressure_pa: np.ndarray
    unreachable: tuple[str, ...]
    target_rad: np.ndarray  # (12,) every joint's target, resting joints at their rest angle
    active: np.ndarray  # (12,) bool: the joints the gesture targets (the others rest)
    slope_pa_per_rad: np.ndarray  # (12 chambers, 12 joints): d pressure / d angle at the plan

    def summary(self) -> str:
        """What the plan sets, e.g. 'pinch_tissue: 4 chambers pressurised, 1 chamber under vacuum'."""
        pressurised = int(np.count_nonzero(self.pressure_pa > VENTED_BELOW_PA))
        vacuum = int(np.count_nonzero(self.pressure_pa < -VENTED_BELOW_PA))
        parts = [
            f"{count} chamber{'' if count == 1 else 's'} {what}"
            for count, what in ((pressurised, "pressurised"), (vacuum, "under vacuum"))
            if count
        ]
        text = f"{self.gesture}: {', '.join(parts) or 'every chamber vented'}"
        if self.unreachable:
            text += f"; beyond reach, held at the pressure limit: {', '.join(self.unreachable)}"
        return text


def with_joints_vented(plan: PressurePlan, joints: tuple[int, ...]) -> PressurePlan:
    """``plan`` on a hand whose ``joints`` are held vented (a scene's inactive joints): their
    chambers at 0 Pa, and neither targeted, trimmed nor waited for."""
    if not joints:
        return plan
    vented = list(joints)
    pressure, active, slope = plan.pressure_pa.copy(), plan.active.copy(), plan.slope_pa_per_rad.copy()
    pressure[vented], active[vented] = 0.0, False
    slope[vented, :] = slope[:, vented] = 0.0
    unreachable = tuple(name for name in plan.unreachable if JOINT_NAMES.index(name) not in joints)
    return dataclasses.replace(
        plan, pressure_pa=pressure, active=active, slope_pa_per_rad=slope, unreachable=unreachable
    )


def plan_gesture(
    gesture: Gesture,
    model: HandModel | TabulatedInverse,
    min_pressure_pa: float = DEFAULT_MIN_PRESSURE_PA,
    max_pressure_pa: float = DEFAULT_MAX_PRESSURE_PA,
) -> PressurePlan:
    """Chamber pressures that hold ``gesture``'s targets (quasi-static, no load), within the limits;
    from the model's exact inverse, or its tabulated one (the same to well below 1 Pa, in a
    fraction of the time)."""
    targets = gesture.resolved_targets(model.rest_angle_rad)
    active = ~np.isnan(gesture.target_rad)
    limits = (min_pressure_pa, max_pressure_pa)
    # One batched inverse: the targets, then each targeted joint nudged (for the slope).
    nudged = np.flatnonzero(active)
    angles = np.repeat(targets[None, :], 1 + nudged.size, axis=0)
    angles[1 + np.arange(nudged.size), nudged] += SLOPE_STEP_RAD
    free = model.pressures_for(angles)
    distal_beyond = ~(np.abs(np.clip(free[0, DISTAL], *limits) - free[0, DISTAL]) <= 1e-6)
    # A distal chamber beyond reach: the proximal pressures for the distal ones that will be sent.
    solved = model.pressures_for(angles, distal_limits_pa=limits) if distal_beyond.any() else free
    needed = solved[0]
    pressure = np.clip(needed, *limits)
    beyond = ~(np.abs(pressure - needed) <= 1e-6)
    beyond[DISTAL] |= distal_beyond
    slope = np.zeros((len(JOINT_NAMES), len(JOINT_NAMES)))
    with np.errstate(invalid="ignore"):  # inf - inf beyond reach: no slope there
        slope[:, nudged] = ((free[1:] - free[0]) / SLOPE_STEP_RAD).T
    slope[~np.isfinite(slope)] = 0.0
    unreachable = tuple(JOINT_NAMES[i] for i in np.flatnonzero(beyond))
    return PressurePlan(gesture.name, pressure, unreachable, targets, active, slope)


@dataclass(frozen=True)
class PressureRamp:
    """A minimum-jerk transition from one pressure vector to another over ``duration_s``: zero rate
    and zero acceleration of the command at both ends (10 x^3 - 15 x^4 + 6 x^5)."""

    start_pa: np.ndarray
    end_pa: np.ndarray
    start_time_s: float
    duration_s: float

    def at(self, time_s: float) -> np.ndarray:
        """Pressures at ``time_s``; the end pressures from ``start_time_s + duration_s`` on."""
        if self.duration_s <= 0.0:
            return self.end_pa
        x = np.clip((time_s - self.start_time_s) / self.duration_s, 0.0, 1.0)
        blend = x * x * x * (10.0 + x * (6.0 * x - 15.0))
        return self.start_pa + blend * (self.end_pa - self.start_pa)

    def finished(self, time_s: float) -> bool:
        return time_s >= self.start_time_s + self.duration_s
