"""A bank's slopes V'(beta) and U'(beta) tabulated, and the coupled inverse computed from them.

The exact slopes cost some thirty numpy passes over the quadrature per call, whatever the number of
angles; a gesture plan needs them at a dozen angles, a fit at tens of candidate rest angles for
every sample. On a uniform grid of ``STEP_RAD`` over each segment's bracket, linear interpolation
reproduces them to better than 1e-6 relative within the operating range (tests/test_aob_fast.py), a
pressure error far below the sensors' resolution, for two gathers and a multiply.
"""

from __future__ import annotations

import numpy as np

from osor_config.table_cache import cached_arrays

from .chamber import ChamberBank
from .hand import HandModel

STEP_RAD = np.deg2rad(0.02)


def _tabulate(bank: ChamberBank, grid_rad: np.ndarray) -> dict[str, np.ndarray]:
    """V' and U' less the stops' part (added exactly when read) of each segment along ``grid_rad``,
    clipped to its bracket: (points, C) each."""
    low, high = bank.bracket
    beta = np.clip(grid_rad[:, None], low, high)
    volume, energy = bank.slopes(beta)
    return {"volume_slope": volume, "energy_slope": energy - bank.stop_slope(beta)}


class SlopeTable:
    """(V', U') of each of a bank's segments at any beta inside its bracket; NaN outside.

    The slopes kink where the closing factor switches (beta = 0, a node of the grid) and at travel
    stops (anywhere): the stops' part is added exactly, not interpolated."""

    def __init__(self, bank: ChamberBank, step_rad: float = STEP_RAD) -> None:
        low, high = bank.bracket
        self.bank, self.low, self.high = bank, low, high
        self.start_rad, self.step_rad = np.floor(float(low.min()) / step_rad) * step_rad, step_rad
        grid = self.start_rad + step_rad * np.arange(int(np.ceil((high.max() - self.start_rad) / step_rad)) + 2)
        tables = cached_arrays("slope_table", (bank, step_rad), lambda: _tabulate(bank, grid))
        self._volume, self._energy = tables["volume_slope"], tables["energy_slope"]
        self._columns = np.arange(bank.size)
        self._last = len(grid) - 1

    def __call__(self, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(V', U') at ``beta`` (..., C): interpolated; NaN where beta is NaN or outside the bracket."""
        beta = np.asarray(beta, dtype=np.float64)
        inside = (beta >= self.low) & (beta <= self.high)
        position = np.where(inside, (beta - self.start_rad) / self.step_rad, 0.0)
        index = np.minimum(position.astype(np.intp), self._last - 1)
        fraction = position - index
        out = []
        for table in (self._volume, self._energy):
            below, above = table[index, self._columns], table[index + 1, self._columns]
            out.append(np.where(inside, below + fraction * (above - below), np.nan))
        return out[0], out[1] + self.bank.stop_slope(beta)


class TabulatedInverse:
    """``HandModel.pressures_for`` from tabulated slopes: the same coupled inverse, for planning
    without the exact slopes' cost."""

    def __init__(self, model: HandModel, step_rad: float = STEP_RAD) -> None:
        self.model = model
        self.rest_angle_rad = model.rest_angle_rad
        self._first = SlopeTable(model.independent, step_rad)
        self._distal = SlopeTable(model.distal, step_rad)

    def pressures_for(
        self, angle_rad: np.ndarray, distal_limits_pa: tuple[float, float] = (-np.inf, np.inf)
    ) -> np.ndarray:
        return self.model.coupled_inverse(angle_rad, distal_limits_pa, self._first, self._distal)
