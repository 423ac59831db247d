"""Rate-independent hysteresis on chamber pressure: a Prandtl-Ishlinskii (PI) play operator.

    y_i   <- min(p + r_i, max(p - r_i, y_i))          one play operator per threshold r_i
    p_eff  = p + |p| / (|p| + p_sigma) * sum_i w_i (y_i - p)

The fade factor makes the loop close at p = 0, so a vented actuator returns to rest. The effective
pressure moves in the direction of p (no spurious reversals) when
``1 - sum(w r) / p_sigma - sum(w) > 0``; construction rejects parameters that violate it
(aob_model.md section 9). State is (C, K): C chambers, K thresholds; time never enters.
"""

from __future__ import annotations

import numpy as np


class HysteresisError(ValueError):
    """Hysteresis parameters that would break the operator's monotonicity."""


class PlayHysteresis:
    def __init__(self, thresholds_pa: np.ndarray, weights: np.ndarray, fade_pa: float, chambers: int) -> None:
        self.thresholds = np.asarray(thresholds_pa, dtype=np.float64)
        self.weights = np.asarray(weights, dtype=np.float64)
        if self.thresholds.shape != self.weights.shape or np.any(self.thresholds < 0) or np.any(self.weights < 0):
            raise HysteresisError("thresholds and weights must be non-negative lists of equal length")
        if not fade_pa > 0:
            raise HysteresisError(f"fade pressure {fade_pa} Pa must be > 0")
        margin = 1 - np.sum(self.weights * self.thresholds) / fade_pa - np.sum(self.weights)
        if margin <= 0:
            raise HysteresisError(
                f"1 - sum(w r)/p_sigma - sum(w) = {margin:.3f} must be > 0, or p_eff can move against p"
            )
        self.fade_pa = fade_pa
        self.state = np.zeros((chambers, len(self.thresholds)))

    def reset(self, pressure_pa: np.ndarray) -> None:
        """Start without memory at the given pressures."""
        self.state[:] = np.asarray(pressure_pa)[:, None]

    def update(self, pressure_pa: np.ndarray) -> np.ndarray:
        """Advance to ``pressure_pa`` (C,) and return the effective pressures (C,)."""
        p = np.asarray(pressure_pa, dtype=np.float64)[:, None]
        self.state = np.minimum(p + self.thresholds, np.maximum(p - self.thresholds, self.state))
        offset = np.sum(self.weights * (self.state - p), axis=1)
        magnitude = np.abs(p[:, 0])
        return p[:, 0] + magnitude / (magnitude + self.fade_pa) * offset
