"""Building blocks of the fast path's tables (osor_actuator.fast): per-interval polynomial
coefficients on a uniform grid, and the equilibrium slope d beta / d p they need.

A table is evaluated as ``c0 + s (c1 + s (c2 + s c3))`` with s in [0, 1] across each interval;
``linear`` tables store (value, difference, 0, 0), ``hermite`` tables the cubic through the end
values and the end slopes.
"""

from __future__ import annotations

import numpy as np

from .chamber import ChamberBank

_FD = 1e-6


def interval_coefficients(
    values: np.ndarray,
    slopes: np.ndarray | None,
    step: float | np.ndarray,
    kind: str,
    slopes_left: np.ndarray | None = None,
) -> np.ndarray:
    """(N-1, ..., 4) polynomial coefficients in s in [0, 1] per interval.

    ``slopes`` are the right-hand limits at each node and ``slopes_left`` (default: the same) the
    left-hand limits, so a kink exactly on a node is reproduced. Linear tables ignore slopes.
    """
    y0, y1 = values[:-1], values[1:]
    if kind == "linear":
        zeros = np.zeros_like(y0)
        return np.stack([y0, y1 - y0, zeros, zeros], axis=-1)
    left = slopes if slopes_left is None else slopes_left
    m0, m1 = slopes[:-1] * step, left[1:] * step
    return np.stack([y0, m0, 3 * (y1 - y0) - 2 * m0 - m1, 2 * (y0 - y1) + m0 + m1], axis=-1)


def equilibrium_slope(bank: ChamberBank, beta: np.ndarray, pressure: np.ndarray, side: int) -> np.ndarray:
    """d beta / d p at an equilibrium, V' / (U'' - p V''), as the limit from above (``side`` +1) or
    below (-1): U'' jumps where the closing factor switches at beta = 0, so each table interval
    takes the limit of its own side. Second derivatives by one-sided differences of the slopes."""
    volume_slope, energy_slope = bank.slopes(beta)
    v_other, u_other = bank.slopes(beta + side * _FD)
    du, dv = (u_other - energy_slope) / (side * _FD), (v_other - volume_slope) / (side * _FD)
    return volume_slope / (du - pressure * dv)
