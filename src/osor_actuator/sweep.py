"""The pressure sweep of an actuator calibration: each chamber up to the upper limit, down to the
lower one and back to vented, slowly enough for the joints to follow.

Chambers are swept in groups that share no joint equation, so one sweep separates them: first the
five proximal chambers with the left palm, then the five distal chambers with the right palm. The
proximal sweep moves the distal joints a little (the coupling leak) and the distal sweep the
proximal ones a lot (the distal line also feeds the proximal segment's ventilation chamber), which
is what lets the fit tell the two segments of a finger apart. Each extreme is held, so that a slow
line (vacuum empties a chamber slowly) still reaches it; the hand rests vented before each group.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_msgs_py.layout import (
    DEFAULT_MAX_PRESSURE_PA,
    DEFAULT_MIN_PRESSURE_PA,
    NUM_CHAMBERS,
    joint_index,
)

from .hand import DISTAL, PROXIMAL

SWEEP_GROUPS: tuple[tuple[int, ...], ...] = (
    (*PROXIMAL.tolist(), joint_index("left_palm")),
    (*DISTAL.tolist(), joint_index("right_palm")),
)


class SweepError(RuntimeError):
    """A sweep that could not run or was cut short; the message says why."""


@dataclass(frozen=True)
class ActuatorSweep:
    """Commanded pressures over time; ``pressures(t)`` is defined from 0 to ``duration_s``."""

    rate_pa_s: float = 30e3  # ramp rate of the command
    low_pa: float = DEFAULT_MIN_PRESSURE_PA
    high_pa: float = DEFAULT_MAX_PRESSURE_PA
    hold_s: float = 1.5  # at each extreme
    rest_s: float = 1.0  # vented, before each group
    groups: tuple[tuple[int, ...], ...] = SWEEP_GROUPS

    def __post_init__(self) -> None:
        if not self.rate_pa_s > 0 or self.hold_s < 0 or self.rest_s < 0:
            raise ValueError(f"a sweep needs a positive rate and holds >= 0, got {self}")
        if not self.low_pa < 0 < self.high_pa:
            raise ValueError(f"a sweep needs low < 0 < high, got {self.low_pa} and {self.high_pa} Pa")

    def _group_knots(self) -> tuple[np.ndarray, np.ndarray]:
        """(times from the group's start, pressures) of one group's waveform."""
        up, down = self.high_pa / self.rate_pa_s, (self.high_pa - self.low_pa) / self.rate_pa_s
        back = -self.low_pa / self.rate_pa_s
        steps = np.array([0.0, self.rest_s, up, self.hold_s, down, self.hold_s, back])
        values = np.array([0.0, 0.0, self.high_pa, self.high_pa, self.low_pa, self.low_pa, 0.0])
        return np.cumsum(steps), values

    @property
    def group_duration_s(self) -> float:
        return float(self._group_knots()[0][-1])

    @property
    def duration_s(self) -> float:
        return self.group_duration_s * len(self.groups)

    def pressures(self, time_s: np.ndarray | float) -> np.ndarray:
        """Commands (..., 12) at ``time_s``: every chamber vented outside its group's span."""
        time_s = np.asarray(time_s, dtype=np.float64)
        knots, values = self._group_knots()
        span = self.group_duration_s
        out = np.zeros((*time_s.shape, NUM_CHAMBERS))
        for number, group in enumerate(self.groups):  # two groups: the loop is not over samples
            local = time_s - number * span
            inside = (local >= 0) & (local <= span)
            out[..., list(group)] = np.where(inside, np.interp(local, knots, values), 0.0)[..., None]
        return out


def last_sweep_span(commanded_s: np.ndarray, sweep: ActuatorSweep | None = None) -> tuple[float, float] | None:
    """(start, end) of the last sweep among the times ``commanded_s`` (sorted) of setpoints that
    are not vented: from its first rest to its last such setpoint; None if there are none.

    Inside a sweep no such setpoints pause for longer than a hold and a rest together (a rest
    between groups, a hold at an extreme, where the setpoint does not change), so a longer pause
    separates two runs: a recording that holds an earlier sweep, or one another commander cut
    short, is read over its last one."""
    sweep = ActuatorSweep() if sweep is None else sweep
    commanded_s = np.asarray(commanded_s, dtype=np.float64)
    if not commanded_s.size:
        return None
    pauses = np.flatnonzero(np.diff(commanded_s) > sweep.hold_s + sweep.rest_s)
    first = commanded_s[pauses[-1] + 1] if pauses.size else commanded_s[0]
    return float(first - sweep.rest_s), float(commanded_s[-1])
