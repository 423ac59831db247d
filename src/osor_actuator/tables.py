"""The fast path: tabulated monotone pressure -> angle maps, vectorised over chambers.

For C chambers (columns) with equilibria beta_c(p) on a uniform pressure grid, a lookup is one
gather of per-interval polynomial coefficients and a Horner step: no per-chamber Python. Tables are
built once from the exact solver; ``linear`` tables store (value, difference), ``hermite`` tables
the cubic through the end values and the exact slopes d beta / dp = V' / (U'' - p V''). Outside
the grid the angle saturates at the end value and the sample is flagged.

Columns may also carry a *moment correction*: for an external moment M the equilibrium is the root
of P(beta) - M W(beta) = p with P = U'/V' and W = 1/V' tabulated on a uniform beta grid; a few
Newton steps from the M = 0 value converge quadratically.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chamber import ChamberBank

_FD = 1e-6


def _coefficients(
    values: np.ndarray,
    slopes: np.ndarray,
    step: float | np.ndarray,
    kind: str,
    slopes_left: np.ndarray | None = None,
) -> np.ndarray:
    """(N-1, ..., 4) polynomial coefficients in s in [0, 1] per interval.

    ``slopes`` are the right-hand limits at each node and ``slopes_left`` (default: the same) the
    left-hand limits, so a kink exactly on a node is reproduced.
    """
    y0, y1 = values[:-1], values[1:]
    if kind == "linear":
        zeros = np.zeros_like(y0)
        return np.stack([y0, y1 - y0, zeros, zeros], axis=-1)
    left = slopes if slopes_left is None else slopes_left
    m0, m1 = slopes[:-1] * step, left[1:] * step
    return np.stack([y0, m0, 3 * (y1 - y0) - 2 * m0 - m1, 2 * (y0 - y1) + m0 + m1], axis=-1)


@dataclass(frozen=True)
class UniformTable:
    """Piecewise polynomial on a uniform grid per column: x0 (C,), step (C,), coefficients (N-1, C, 4)."""

    x0: np.ndarray
    step: np.ndarray
    coefficients: np.ndarray

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values, outside) for x of shape (C,)."""
        intervals = self.coefficients.shape[0]
        u = (x - self.x0) / self.step
        outside = (u < 0) | (u > intervals)
        u = np.clip(u, 0.0, intervals)
        index = np.minimum(u.astype(np.intp), intervals - 1)
        s = u - index
        c = self.coefficients[index, np.arange(len(index))]
        return c[:, 0] + s * (c[:, 1] + s * (c[:, 2] + s * c[:, 3])), outside

    def derivative(self, x: np.ndarray) -> np.ndarray:
        """d value / dx at x (C,), from the same polynomials."""
        intervals = self.coefficients.shape[0]
        u = np.clip((x - self.x0) / self.step, 0.0, intervals)
        index = np.minimum(u.astype(np.intp), intervals - 1)
        s = u - index
        c = self.coefficients[index, np.arange(len(index))]
        return (c[:, 1] + s * (2 * c[:, 2] + 3 * s * c[:, 3])) / self.step


def equilibrium_slope(bank: ChamberBank, beta: np.ndarray, pressure: np.ndarray, side: int = 0) -> np.ndarray:
    """d beta / d p at an equilibrium: V' / (U'' - p V'').

    Second derivatives by finite differences of the analytic slopes: central (``side`` 0), or the
    one-sided limit from above (+1) or below (-1) where U'' jumps (the closing factor at beta = 0).
    """
    volume_slope, energy_slope = bank.slopes(beta)
    if side == 0:
        v_up, u_up = bank.slopes(beta + _FD)
        v_down, u_down = bank.slopes(beta - _FD)
        du, dv = (u_up - u_down) / (2 * _FD), (v_up - v_down) / (2 * _FD)
    else:
        v_other, u_other = bank.slopes(beta + side * _FD)
        du, dv = (u_other - energy_slope) / (side * _FD), (v_other - volume_slope) / (side * _FD)
    return volume_slope / (du - pressure * dv)


def pressure_table(bank: ChamberBank, low_pa: float, high_pa: float, points: int, kind: str) -> UniformTable:
    """beta(p) of every chamber of ``bank`` on ``points`` pressures from low to high."""
    pressure = np.broadcast_to(np.linspace(low_pa, high_pa, points)[:, None], (points, bank.size))
    beta = bank.solve(pressure).beta_rad
    slopes = equilibrium_slope(bank, beta, pressure) if kind == "hermite" else np.zeros_like(beta)
    step = (high_pa - low_pa) / (points - 1)
    return UniformTable(np.full(bank.size, low_pa), np.full(bank.size, step), _coefficients(beta, slopes, step, kind))


@dataclass(frozen=True)
class MomentTables:
    """P(beta) = U'/V' and W(beta) = 1/V' on a uniform beta grid per chamber, and V(beta)."""

    pressure: UniformTable
    inverse_volume_slope: UniformTable
    volume: UniformTable

    @classmethod
    def build(cls, bank: ChamberBank, beta_low: np.ndarray, beta_high: np.ndarray, points: int) -> MomentTables:
        beta = np.linspace(beta_low, beta_high, points)  # (N, C)
        step = (beta_high - beta_low) / (points - 1)
        volume_slope, energy_slope = bank.slopes(beta)
        v_up, u_up = bank.slopes(beta + _FD)
        v_down, u_down = bank.slopes(beta - _FD)
        dv = (v_up - v_down) / (2 * _FD)
        du = (u_up - u_down) / (2 * _FD)
        p = energy_slope / volume_slope
        dp = (du * volume_slope - energy_slope * dv) / volume_slope**2
        w = 1 / volume_slope
        dw = -dv / volume_slope**2
        volume = bank.volume(beta)
        return cls(
            UniformTable(beta_low, step, _coefficients(p, dp, step, "hermite")),
            UniformTable(beta_low, step, _coefficients(w, dw, step, "hermite")),
            UniformTable(beta_low, step, _coefficients(volume, volume_slope, step, "hermite")),
        )

    def correct(self, beta: np.ndarray, pressure_pa: np.ndarray, moment_nm: np.ndarray, steps: int = 3) -> np.ndarray:
        """Newton steps on P(beta) - M W(beta) = p, from ``beta`` (the M = 0 equilibrium)."""
        for _ in range(steps):
            residual = self.pressure(beta)[0] - moment_nm * self.inverse_volume_slope(beta)[0] - pressure_pa
            slope = self.pressure.derivative(beta) - moment_nm * self.inverse_volume_slope.derivative(beta)
            beta = beta - residual / slope
        return beta
