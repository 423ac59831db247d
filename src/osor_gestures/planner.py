"""From joint-angle targets to chamber pressures, and smooth transitions between pressure vectors.

The angle -> pressure map is the AOB model's closed-form coupled inverse (osor_actuator.HandModel:
a finger's two chambers are solved together, since the distal line also feeds the proximal
segment's ventilation chamber). Closed-loop correction and calibration will refine it behind the
same call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_actuator import HandModel
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, JOINT_NAMES

from .library import Gesture


@dataclass(frozen=True)
class PressurePlan:
    """Pressures for a gesture and the joints whose chambers would need more than the limits allow."""

    gesture: str
    pressure_pa: np.ndarray
    unreachable: tuple[str, ...]

    def summary(self) -> str:
        text = f"{self.gesture}: {np.count_nonzero(np.abs(self.pressure_pa) > 500.0)} chambers pressurised"
        if self.unreachable:
            text += f"; beyond reach, held at the pressure limit: {', '.join(self.unreachable)}"
        return text


def plan_gesture(
    gesture: Gesture,
    model: HandModel,
    min_pressure_pa: float = DEFAULT_MIN_PRESSURE_PA,
    max_pressure_pa: float = DEFAULT_MAX_PRESSURE_PA,
) -> PressurePlan:
    """Chamber pressures that hold ``gesture``'s targets (quasi-static, no load), within the limits."""
    needed = model.pressures_for(gesture.resolved_targets(model.rest_angle_rad))
    pressure = np.clip(needed, min_pressure_pa, max_pressure_pa)
    unreachable = tuple(JOINT_NAMES[i] for i in np.flatnonzero(~(np.abs(pressure - needed) <= 1e-6)))
    return PressurePlan(gesture.name, pressure, unreachable)


@dataclass(frozen=True)
class PressureRamp:
    """A smooth (smoothstep) transition from one pressure vector to another over ``duration_s``."""

    start_pa: np.ndarray
    end_pa: np.ndarray
    start_time_s: float
    duration_s: float

    def at(self, time_s: float) -> np.ndarray:
        """Pressures at ``time_s``; the end pressures from ``start_time_s + duration_s`` on."""
        if self.duration_s <= 0.0:
            return self.end_pa
        x = np.clip((time_s - self.start_time_s) / self.duration_s, 0.0, 1.0)
        blend = x * x * (3.0 - 2.0 * x)
        return self.start_pa + blend * (self.end_pa - self.start_pa)

    def finished(self, time_s: float) -> bool:
        return time_s >= self.start_time_s + self.duration_s
