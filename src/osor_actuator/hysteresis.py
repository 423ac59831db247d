"""Rate-independent hysteresis on chamber pressure: a Prandtl-Ishlinskii (PI) play operator.

    y_i   <- min(p + r_i, max(p - r_i, y_i))          one play operator per threshold r_i
    p_eff  = p + |p| / (|p| + p_sigma) * sum_i w_i (y_i - p)

The fade factor makes the loop close at p = 0, so a vented actuator returns to rest. The effective
pressure moves in the direction of p (no spurious reversals) when
``1 - sum(w r) / p_sigma - sum(w) > 0``; construction rejects parameters that violate it
(aob_model.md section 9). State is (C, K): C chambers, K thresholds; time never enters. A pressure
that is not finite (a gap in a recording) gives a NaN effective pressure and leaves that chamber's
memory as it was, so one missing sample cannot poison every later one.
"""

from __future__ import annotations

import numpy as np


class HysteresisError(ValueError):
    """Hysteresis parameters that would break the operator's monotonicity."""


class PlayHysteresis:
    """The operator on C chambers; ``weights`` (K,) for all of them alike, or (C, K) one row each."""

    def __init__(self, thresholds_pa: np.ndarray, weights: np.ndarray, fade_pa: float, chambers: int) -> None:
        self.thresholds = np.asarray(thresholds_pa, dtype=np.float64)
        self.weights = np.asarray(weights, dtype=np.float64)
        if (
            self.thresholds.ndim != 1
            or self.weights.shape not in (self.thresholds.shape, (chambers, *self.thresholds.shape))
            or np.any(self.thresholds < 0)
            or np.any(self.weights < 0)
        ):
            raise HysteresisError(
                "thresholds must be a non-negative list and weights one of equal length (or one per chamber)"
            )
        if not fade_pa > 0:
            raise HysteresisError(f"fade pressure {fade_pa} Pa must be > 0")
        margin = np.min(1 - np.sum(self.weights * self.thresholds, axis=-1) / fade_pa - np.sum(self.weights, axis=-1))
        if margin <= 0:
            raise HysteresisError(
                f"1 - sum(w r)/p_sigma - sum(w) = {margin:.3f} must be > 0, or p_eff can move against p"
            )
        self.fade_pa = fade_pa
        self.state = np.zeros((chambers, len(self.thresholds)))

    def reset(self, pressure_pa: np.ndarray) -> None:
        """Start without memory at the given pressures."""
        self.state[:] = np.asarray(pressure_pa)[:, None]

    def series(self, pressure_pa: np.ndarray) -> np.ndarray:
        """The effective pressures (n, C) along pressures (n, C), as ``update`` row by row gives
        them, from the current state, which ends at the last row's."""
        p = np.asarray(pressure_pa, dtype=np.float64)
        if not len(p):
            return p.copy()
        if not np.isfinite(p).all():  # rare: the scan cannot skip samples, single updates can
            return np.array([self.update(row) for row in p])
        states = play_series(p, self.thresholds, self.state)
        self.state = states[-1].copy()
        offset = np.sum(self.weights * (states - p[:, :, None]), axis=2)
        magnitude = np.abs(p)
        return p + magnitude / (magnitude + self.fade_pa) * offset

    def effective_after(self, pressure_pa: np.ndarray) -> np.ndarray:
        """The effective pressures once each chamber has moved monotonically from the present state
        to ``pressure_pa`` (C,) or (C, M) (M candidates each; a ramp's end); the state is left as it
        is. A monotone path's clamps compose into its last one, so the path itself does not matter."""
        p = np.asarray(pressure_pa, dtype=np.float64)
        shape = p.shape
        p = p.reshape(len(self.state), -1)
        played = np.clip(self.state[:, None, :], p[..., None] - self.thresholds, p[..., None] + self.thresholds)
        weights = self.weights if self.weights.ndim == 1 else self.weights[:, None, :]
        magnitude = np.abs(p)
        effective = p + magnitude / (magnitude + self.fade_pa) * np.sum(weights * (played - p[..., None]), axis=-1)
        return effective.reshape(shape)

    def input_for(self, effective_pa: np.ndarray, low_pa: float, high_pa: float) -> np.ndarray:
        """The pressures (C,) within [low, high] whose monotone approach from the present state gives
        ``effective_pa`` (C,), or the limit nearest to it; 0 where the target is 0.

        Exact: between the inputs where a play operator's clamp engages (p = y -+ r) and p = 0,
        each clamp is fixed, the offset is A + B p and the fade s p / (s p + p_sigma), so
        ``p + fade (A + B p) = T`` is the quadratic s (1 + B) p^2 + (p_sigma + s (A - T)) p - T p_sigma
        = 0. The effective pressure rises strictly with p (the operator's margin), so one segment
        holds the crossing and one of its roots."""
        target = np.asarray(effective_pa, dtype=np.float64)
        rows = np.arange(len(self.state))
        ends = np.full((len(self.state), 1), 0.0)
        points = np.concatenate(
            [self.state - self.thresholds, self.state + self.thresholds, ends, ends + low_pa, ends + high_pa], axis=1
        )
        points = np.sort(np.clip(points, low_pa, high_pa), axis=1)
        below = np.count_nonzero(self.effective_after(points) <= target[:, None], axis=1)
        index = np.clip(below - 1, 0, points.shape[1] - 2)
        low, high = points[rows, index], points[rows, index + 1]
        middle = 0.5 * (low + high)
        sign = np.where(middle >= 0.0, 1.0, -1.0)
        offset = self.state - middle[:, None]
        free = np.abs(offset) < self.thresholds
        a_term = np.sum(self.weights * np.where(free, self.state, np.sign(offset) * self.thresholds), axis=1)
        b_term = -np.sum(self.weights * free, axis=1)
        a = sign * (1.0 + b_term)
        b = self.fade_pa + sign * (a_term - target)
        c = -target * self.fade_pa
        q = -0.5 * (b + np.where(b >= 0.0, 1.0, -1.0) * np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0)))
        with np.errstate(divide="ignore", invalid="ignore"):
            roots = np.stack([q / a, np.where(q != 0.0, c / q, q / a)])
        outside = np.maximum(low - roots, 0.0) + np.maximum(roots - high, 0.0)
        root = roots[np.argmin(np.nan_to_num(outside, nan=np.inf), axis=0), rows]
        return np.where(target == 0.0, 0.0, np.clip(root, low, high))

    def update(self, pressure_pa: np.ndarray) -> np.ndarray:
        """Advance to ``pressure_pa`` (C,) and return the effective pressures (C,)."""
        p = np.asarray(pressure_pa, dtype=np.float64)[:, None]
        played = np.minimum(p + self.thresholds, np.maximum(p - self.thresholds, self.state))
        known = np.isfinite(p)
        self.state = played if known.all() else np.where(known, played, self.state)
        offset = np.sum(self.weights * (self.state - p), axis=1)
        magnitude = np.abs(p[:, 0])
        return p[:, 0] + magnitude / (magnitude + self.fade_pa) * offset


def play_series(pressure_pa: np.ndarray, thresholds: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """Play operators' outputs (n, C, K) along ``pressure_pa`` (n, C), from ``initial`` (C, K).

    Step k clamps the output to [p_k - r, p_k + r]. A chain of clamps is a clamp, and clamping
    into [a1, b1] then [a2, b2] is clamping into [clip(a1, a2, b2), clip(b1, a2, b2)]: the prefix
    compositions of the n steps come from log2(n) vectorised passes (a Hillis-Steele scan), not a
    Python loop over the samples."""
    p = pressure_pa[:, :, None]
    low, high = p - thresholds, p + thresholds
    shift = 1
    while shift < len(p):
        earlier_low, earlier_high = low[:-shift], high[:-shift]
        later_low, later_high = low[shift:], high[shift:]
        composed_low = np.clip(earlier_low, later_low, later_high)
        composed_high = np.clip(earlier_high, later_low, later_high)
        low[shift:], high[shift:] = composed_low, composed_high
        shift *= 2
    return np.clip(np.broadcast_to(initial, low.shape), low, high)
