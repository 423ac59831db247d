"""Gesture step responses: how each chamber's pressure, and its joint, followed a change of setpoints.

A gesture moves the setpoints from one hold to the next (the gesture node ramps them over its
transition time; the driver slew-limits them). A chamber's *transition* is a run of changes of its
setpoint with no pause longer than ``HOLD_MIN_S``; the hold after it lasts until the chamber's next
transition (changes under ``CHANGE_MIN_PA`` are rounding, not moves). For each transition by at
least ``STEP_MIN_PA``, measured from its first change:

* rise time: from 10 % to 90 % of the way from the old setpoint to the new;
* overshoot: how far past the new setpoint it went, in % of the step;
* settling time: until it stays within ``max(SETTLE_FRACTION * step, SETTLE_MIN_PA)`` of the new
  setpoint for the rest of the hold (NaN: it never did);
* error: the mean offset from the new setpoint over the last quarter of the hold.

The chamber's joint (joint i is moved by chamber i) gets the same measures on its angle, relative
to where it came to rest, and its error against the model's equilibrium at the new setpoints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_actuator import HandModel

from .recorded import RecordedHand, Series

HOLD_MIN_S = 0.25
CHANGE_MIN_PA = 1.0  # smaller setpoint changes are rounding (a planner's float noise), not moves
STEP_MIN_PA = 5e3
SETTLE_FRACTION = 0.05
SETTLE_MIN_PA = 2e3
SETTLE_MIN_RAD = np.deg2rad(1.0)
FINAL_FRACTION = 0.25  # the end of a hold that counts as final


@dataclass(frozen=True)
class Transition:
    chamber: int
    start_s: float  # first setpoint change
    end_s: float  # last setpoint change: the new setpoint reached
    hold_end_s: float  # the chamber's next transition, or the recording's end
    before_pa: float
    after_pa: float
    setpoints_after_pa: np.ndarray  # (12,) every chamber's setpoint when this one's was reached


@dataclass(frozen=True)
class Response:
    """One quantity's response to one step (times in s from the transition's start)."""

    rise_time_s: float
    overshoot_percent: float
    settling_time_s: float
    final_error: float  # Pa for pressures, rad for angles
    final_value: float


@dataclass(frozen=True)
class StepResponse:
    start_s: float
    chamber: int
    before_pa: float
    after_pa: float
    pressure: Response
    angle: Response  # final_error: recorded minus the model's equilibrium at the new setpoints


def transitions(setpoints: Series, chamber: int, end_s: float) -> list[Transition]:
    """The transitions of one chamber's setpoint in a recording that ends at ``end_s``."""
    values, time_s = setpoints.values, setpoints.time_s
    column = values[:, chamber]
    changed = np.flatnonzero(np.abs(np.diff(column)) > CHANGE_MIN_PA) + 1
    if changed.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(time_s[changed]) > HOLD_MIN_S)
    firsts = changed[np.concatenate([[0], breaks + 1])]
    lasts = changed[np.concatenate([breaks, [changed.size - 1]])]
    hold_ends = np.append(time_s[firsts[1:]], end_s)
    return [
        Transition(
            chamber,
            float(time_s[f]),
            float(time_s[last]),
            float(h),
            float(column[f - 1]),
            float(column[last]),
            values[last].copy(),
        )
        for f, last, h in zip(firsts, lasts, hold_ends, strict=True)
    ]


def respond(time_s: np.ndarray, value: np.ndarray, start: float, target: float, band: float) -> Response:
    """The measures of ``value`` (from ``start`` towards ``target``), ``time_s`` from the step's start."""
    step = target - start
    fraction = (value - start) / step
    final = value[time_s >= time_s[-1] * (1 - FINAL_FRACTION)] if time_s.size else value
    rise = float("nan")
    reach_10, reach_90 = np.flatnonzero(fraction >= 0.1), np.flatnonzero(fraction >= 0.9)
    if reach_10.size and reach_90.size:
        rise = float(time_s[reach_90[0]] - time_s[reach_10[0]])
    outside = np.flatnonzero(np.abs(value - target) > band)
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == value.size - 1:
        settling = float("nan")  # still outside the band at the end of the hold
    else:
        settling = float(time_s[outside[-1] + 1])
    overshoot = max(0.0, float(np.nanmax(fraction)) - 1.0) * 100.0 if fraction.size else float("nan")
    final_value = float(np.mean(final)) if final.size else float("nan")
    return Response(rise, overshoot, settling, final_value - target, final_value)


def step_responses(hand: RecordedHand, chambers: list[int], model: HandModel) -> list[StepResponse]:
    """Every step of the ``chambers``' setpoints in a recording, with its pressure and angle
    responses, in time order."""
    pressure, angle = hand.pressure_pa, hand.angle_rad
    if len(pressure) == 0 or len(hand.setpoint_pa) == 0:
        return []
    end_s = float(max(pressure.time_s[-1], angle.time_s[-1] if len(angle) else 0.0))
    found = [
        t
        for c in chambers
        for t in transitions(hand.setpoint_pa, c, end_s)
        if abs(t.after_pa - t.before_pa) >= STEP_MIN_PA
    ]
    found.sort(key=lambda t: (t.start_s, t.chamber))
    if not found:
        return []
    model_angles = model.equilibrium(np.array([t.setpoints_after_pa for t in found])).angle_rad
    out = []
    for transition, model_angle in zip(found, model_angles, strict=True):
        c = transition.chamber
        p_window = (pressure.time_s >= transition.start_s) & (pressure.time_s < transition.hold_end_s)
        if np.count_nonzero(p_window) < 4:
            continue
        a_window = (angle.time_s >= transition.start_s) & (angle.time_s < transition.hold_end_s)
        band = max(SETTLE_FRACTION * abs(transition.after_pa - transition.before_pa), SETTLE_MIN_PA)
        p_response = respond(
            pressure.time_s[p_window] - transition.start_s,
            pressure.values[p_window, c],
            transition.before_pa,
            transition.after_pa,
            band,
        )
        a_response = _angle_response(angle, a_window, transition, float(model_angle[c]))
        out.append(
            StepResponse(transition.start_s, c, transition.before_pa, transition.after_pa, p_response, a_response)
        )
    return out


def _angle_response(angle: Series, window: np.ndarray, transition: Transition, model_rad: float) -> Response:
    nan = Response(float("nan"), float("nan"), float("nan"), float("nan"), float("nan"))
    values = angle.values[window, transition.chamber]
    if values.size < 4 or not np.isfinite(values).all():
        return nan
    time_s = angle.time_s[window] - transition.start_s
    final = float(np.mean(values[time_s >= time_s[-1] * (1 - FINAL_FRACTION)]))
    if abs(final - values[0]) < SETTLE_MIN_RAD:
        return nan  # the joint hardly moved (blocked, or held by the other chamber): no step to measure
    band = max(SETTLE_FRACTION * abs(final - values[0]), SETTLE_MIN_RAD)
    response = respond(time_s, values, float(values[0]), final, band)
    return Response(
        response.rise_time_s, response.overshoot_percent, response.settling_time_s, final - model_rad, final
    )
