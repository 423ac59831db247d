"""How closely each chamber's pressure followed its setpoint.

The error is the measured pressure minus the setpoint in force at that moment (the last one sent:
setpoints are held between messages). Over every sample it includes the lag behind a moving
setpoint; over the *held* samples (the setpoint unchanged for ``SETTLED_AFTER_S`` or more) it is the
regulator's steady-state error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .recorded import RecordedHand
from .steps import CHANGE_MIN_PA

SETTLED_AFTER_S = 1.0


@dataclass(frozen=True)
class Tracking:
    chamber: int
    samples: int
    rms_pa: float
    p95_abs_pa: float
    max_abs_pa: float
    held_samples: int
    held_rms_pa: float
    held_max_abs_pa: float


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2))) if values.size else float("nan")


def _max_abs(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else float("nan")


def tracking(hand: RecordedHand, chambers: list[int]) -> list[Tracking]:
    """Tracking errors of ``chambers`` (empty without pressures or setpoints)."""
    pressure, setpoints = hand.pressure_pa, hand.setpoint_pa
    if len(pressure) == 0 or len(setpoints) == 0:
        return []
    error = pressure.values - setpoints.held_at(pressure.time_s)
    out = []
    for c in chambers:
        e = error[:, c]
        valid = np.isfinite(e)
        changes = np.flatnonzero(np.abs(np.diff(setpoints.values[:, c])) > CHANGE_MIN_PA) + 1
        change_times = np.concatenate([[setpoints.time_s[0]], setpoints.time_s[changes]])
        last_change = change_times[np.maximum(np.searchsorted(change_times, pressure.time_s, side="right") - 1, 0)]
        held = pressure.time_s - last_change >= SETTLED_AFTER_S
        e_all, e_held = e[valid], e[valid & held]
        out.append(
            Tracking(
                c,
                int(e_all.size),
                _rms(e_all),
                float(np.percentile(np.abs(e_all), 95)) if e_all.size else float("nan"),
                _max_abs(e_all),
                int(e_held.size),
                _rms(e_held),
                _max_abs(e_held),
            )
        )
    return out
