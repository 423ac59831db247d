"""Validation of pressure commands before anything reaches the wire."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_msgs_py.layout import CHAMBER_NAMES, DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, NUM_CHAMBERS


class CommandError(ValueError):
    """A pressure command that was rejected; the message says why."""


@dataclass(frozen=True)
class PressureLimits:
    """Per-chamber gauge pressure limits in Pa."""

    min_pa: np.ndarray
    max_pa: np.ndarray

    @classmethod
    def uniform(
        cls, min_pa: float = DEFAULT_MIN_PRESSURE_PA, max_pa: float = DEFAULT_MAX_PRESSURE_PA
    ) -> PressureLimits:
        if not min_pa < max_pa:
            raise CommandError(f"minimum pressure {min_pa} Pa must be below the maximum {max_pa} Pa")
        return cls(np.full(NUM_CHAMBERS, float(min_pa)), np.full(NUM_CHAMBERS, float(max_pa)))


@dataclass(frozen=True)
class ValidatedCommand:
    """A command ready to send, and which chambers were clamped to their limits."""

    pressure_pa: np.ndarray
    clamped: np.ndarray  # bool per chamber

    def clamp_report(self) -> str:
        names = [CHAMBER_NAMES[i] for i in np.flatnonzero(self.clamped)]
        return f"clamped to limits: {', '.join(names)}" if names else ""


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
