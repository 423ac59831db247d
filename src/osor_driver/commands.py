"""Validation of pressure commands before anything reaches the wire."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_msgs_py.layout import CHAMBER_NAMES, DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, NUM_CHAMBERS


class CommandError(ValueError):
    """A pressure command that was rejected; the message says why."""


@dataclass(frozen=True)
class PressureLimits:
    """Per-chamber gauge pressure limits in Pa; equal limits pin a chamber (0 Pa: held vented)."""

    min_pa: np.ndarray
    max_pa: np.ndarray

    def __post_init__(self) -> None:
        for name in ("min_pa", "max_pa"):
            values = np.asarray(getattr(self, name), dtype=np.float64)
            if values.shape != (NUM_CHAMBERS,) or not np.all(np.isfinite(values)):
                raise CommandError(f"{name} needs {NUM_CHAMBERS} finite values, got {values!r}")
            object.__setattr__(self, name, values)
        bad = np.flatnonzero(~(self.min_pa <= self.max_pa))
        if bad.size:
            i = bad[0]
            raise CommandError(
                f"{CHAMBER_NAMES[i]}: minimum {self.min_pa[i]:.0f} Pa is above maximum {self.max_pa[i]:.0f} Pa"
            )

    @classmethod
    def uniform(
        cls, min_pa: float = DEFAULT_MIN_PRESSURE_PA, max_pa: float = DEFAULT_MAX_PRESSURE_PA
    ) -> PressureLimits:
        return cls(np.full(NUM_CHAMBERS, float(min_pa)), np.full(NUM_CHAMBERS, float(max_pa)))


@dataclass(frozen=True)
class ValidatedCommand:
    """A command ready to send, and which chambers were clamped to their limits."""

    pressure_pa: np.ndarray
    clamped: np.ndarray  # bool per chamber

    def clamp_report(self) -> str:
        names = [CHAMBER_NAMES[i] for i in np.flatnonzero(self.clamped)]
        return f"clamped to limits: {', '.join(names)}" if names else ""


class SlewLimiter:
    """Moves setpoints toward their targets no faster than a per-chamber rate (Pa/s)."""

    def __init__(self, rate_pa_per_s: np.ndarray) -> None:
        rate = np.broadcast_to(np.asarray(rate_pa_per_s, dtype=np.float64), (NUM_CHAMBERS,)).copy()
        if np.any(~(rate > 0)):
            raise CommandError(f"slew rates must be > 0 Pa/s, got {rate}")
        self.rate_pa_per_s = rate

    def step(self, current_pa: np.ndarray, target_pa: np.ndarray, dt_s: float) -> np.ndarray:
        """The setpoints ``dt_s`` later: the target where it is within reach, else one rate-step toward it."""
        limit = self.rate_pa_per_s * dt_s
        return current_pa + np.clip(target_pa - current_pa, -limit, limit)


def validate_command(values_pa: np.ndarray, limits: PressureLimits) -> ValidatedCommand:
    """Reject wrong lengths and non-finite values; clamp to the limits."""
    values = np.asarray(values_pa, dtype=np.float64)
    if values.shape != (NUM_CHAMBERS,):
        raise CommandError(f"expected {NUM_CHAMBERS} chamber pressures, got shape {values.shape}")
    bad = ~np.isfinite(values)
    if bad.any():
        names = ", ".join(CHAMBER_NAMES[i] for i in np.flatnonzero(bad))
        raise CommandError(f"non-finite pressure for {names}: command rejected")
    clamped_values = np.clip(values, limits.min_pa, limits.max_pa)
    return ValidatedCommand(clamped_values, clamped_values != values)


class RefusalLog:
    """One log line per streak of refused commands, not one per message: a gesture's ramp sends 50
    commands a second, and a refused ramp is one event. The streak ends when a command is accepted
    or the reason changes; then how many were refused in it is told once."""

    def __init__(self) -> None:
        self._reason = ""
        self._count = 0

    def refused(self, reason: str) -> list[str]:
        """Lines to log for a refused command (none while the same reason repeats)."""
        if reason == self._reason:
            self._count += 1
            return []
        lines = self._summary()
        self._reason, self._count = reason, 1
        return [*lines, f"pressure command rejected: {reason}"]

    def accepted(self) -> list[str]:
        """Lines to log once a command is accepted again."""
        lines = self._summary()
        self._reason, self._count = "", 0
        return lines

    def _summary(self) -> list[str]:
        if self._count > 1:
            return [f"{self._count} pressure commands rejected in all: {self._reason}"]
        return []
