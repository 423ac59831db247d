"""The hand's fast path: 12 quasi-static joint angles from 12 pressures in two table lookups.

Every column is tabulated against its own effective pressure on a uniform grid of its own, placed
so that the pressures where beta(p) kinks lie on nodes (0 Pa, where the closing factor switches;
a palm's travel stops): proximal columns against f_a p_prox + (1 - f_a) p_dist, distal and palm
columns against their line pressure. The one other
input, the moment M = chi f_a p_prox V_D'(b_D) that the proximal pressure leaks onto the distal
segment, is an equivalent pressure shift: ``P_S(b) - M / V_S'(b) = p`` means the distal segment
sits where it would at ``p + M / V_S'(b)``. V_S' is smooth (the closing factor acts on energy
only), so with q = M / V_S'(b0) and kappa = (V_S''/V_S') d b / d p tabulated,

    b_S = b0(p + q (1 - kappa q))        (error O(q^3))

One lookup for all 12 columns gives b0 and the auxiliary V', kappa; a second lookup of the 5 distal
columns gives b_S. Each lookup is one gather of per-interval cubic (or linear) coefficients and a
Horner step; columns are kept contiguous internally (proximal, distal, palms) so no per-chamber
Python and no fancy indexing runs per call except the final reorder.

The segment table holds V(b), V'(b) and U'(b) per column on a uniform angle grid: the line
volumes, and the moments of joints that contact holds away from their equilibrium
(``HandModel.held_moments_nm``, linear in the pressures given V' and U').
"""

from __future__ import annotations

import numpy as np

from osor_config.table_cache import cached_arrays

from .chamber import ChamberBank
from .hand import DISTAL, PALMS, PROXIMAL, HandModel
from .tables import equilibrium_slope, interval_coefficients

_FD = 1e-6
SEGMENT_POINTS = 2001  # linear V(beta), V'(beta), U'(beta) per column over the table's angle range
_ORDER = np.concatenate([PROXIMAL, DISTAL, PALMS])  # internal column -> joint
_TO_JOINTS = np.argsort(_ORDER)  # joint -> internal column
_P, _D = slice(0, 5), slice(5, 10)


def kink_aligned_grid(low_pa: float, high_pa: float, points: int, kinks_pa: list[float]) -> tuple[float, float]:
    """(first node, step) of ``points`` uniform pressures covering about [low, high] with the first
    two of ``kinks_pa`` (sorted) exactly on nodes: the step is adjusted by less than one part in
    the number of intervals between them. (The same for any quantity: the segment table aligns
    angles with it.)"""
    step = (high_pa - low_pa) / (points - 1)
    if len(kinks_pa) >= 2:
        intervals = max(1, round((kinks_pa[1] - kinks_pa[0]) / step))
        step = (kinks_pa[1] - kinks_pa[0]) / intervals
    anchor = kinks_pa[0] if kinks_pa else 0.0
    return anchor - round((anchor - low_pa) / step) * step, step


def _kinks_pa(bank: ChamberBank, low_pa: float, high_pa: float) -> list[list[float]]:
    """Per chamber of ``bank``, the pressures inside [low, high] where beta(p) has a kink, sorted:
    0 Pa where a closing factor switches, and the pressures that reach the travel stops."""
    stops = np.stack([bank.stop_low, bank.stop_high])  # (2, C), infinite where there is none
    at_stops = np.where(np.isfinite(stops), bank.pressure(np.where(np.isfinite(stops), stops, 0.0)), np.nan)
    kinks = []
    for c in range(bank.size):
        found = [float(p) for p in at_stops[:, c] if low_pa < p < high_pa]  # NaN compares false
        kinks.append(sorted(found + ([] if bank.closing_factor[c] == 1.0 else [0.0])))
    return kinks


def _banks(model: HandModel) -> tuple[tuple[slice, ChamberBank], ...]:
    """Each chamber bank of ``model`` with its internal columns: proximal, distal, palms."""
    return ((_P, model.proximal), (_D, model.distal), (slice(10, 12), model.palm))


def _tabulate(
    model: HandModel, low_pa: float, high_pa: float, points: int, interpolation: str
) -> dict[str, np.ndarray]:
    """The fast path's tables: per-interval polynomial coefficients of (beta, V', kappa) on each
    column's kink-aligned grid, and the segment table of volumes and slopes (module docstring)."""
    banks = _banks(model)
    kinks = [k for _, bank in banks for k in _kinks_pa(bank, low_pa, high_pa)]  # per internal column
    first, step = np.array([kink_aligned_grid(low_pa, high_pa, points, k) for k in kinks]).T
    grid = first + step * np.arange(points)[:, None]  # (points, 12)
    values = np.zeros((points, 12, 3))
    right = np.zeros((points, 12))
    left = np.zeros((points, 12))
    middle = np.zeros((points - 1, 12))  # exact beta at each interval's midpoint
    for columns, bank in banks:
        pressure = grid[:, columns]
        beta = bank.solve(pressure).beta_rad
        middle[:, columns] = bank.solve((pressure[:-1] + pressure[1:]) / 2).beta_rad
        right[:, columns] = equilibrium_slope(bank, beta, pressure, side=+1)
        left[:, columns] = equilibrium_slope(bank, beta, pressure, side=-1)
        volume_slope = bank.volume_slope(beta)
        curvature = (bank.volume_slope(beta + _FD) - bank.volume_slope(beta - _FD)) / (2 * _FD)
        values[:, columns, 0] = beta
        values[:, columns, 1] = volume_slope
        values[:, columns, 2] = curvature / volume_slope * right[:, columns]
    # beta: cubic through exact values and one-sided slopes; V' and kappa only shift the
    # distal pressure by ~1 kPa, so linear interpolation is ample for them.
    beta_coefficients = interval_coefficients(values[:, :, 0], right, step, interpolation, left)
    if interpolation == "hermite":
        # A kink inside an interval (a palm's second stop, if its grid could not hold both)
        # makes the cubic overshoot; there the chord is closer. Keep, per interval, whichever
        # is closer to the exact midpoint.
        linear = interval_coefficients(values[:, :, 0], right, step, "linear")
        at_middle = (beta_coefficients * 0.5 ** np.arange(4)).sum(-1)
        chord_better = np.abs(linear[..., 0] + 0.5 * linear[..., 1] - middle) < np.abs(at_middle - middle)
        beta_coefficients = np.where(chord_better[..., None], linear, beta_coefficients)
    coefficients = np.concatenate(
        [beta_coefficients[:, :, None, :], interval_coefficients(values[:, :, 1:], None, step, "linear")], axis=2
    )
    volume_low, volume_step, volume, segment_slopes = _segment_table(model, values[[0, -1], :, 0], SEGMENT_POINTS)
    return {
        "coefficients": coefficients,
        "first_pa": first,
        "step_pa": step,
        "volume_low_rad": volume_low,
        "volume_step_rad": volume_step,
        "volume_m3": volume,
        "segment_slopes": segment_slopes,
    }


class FastHand:
    """Tabulated forward map of a HandModel; see the module docstring. Tabulating takes over half a
    second and depends on the model and the grid alone, so the tables are kept on disk between
    runs (osor_config.table_cache)."""

    def __init__(
        self, model: HandModel, low_pa: float, high_pa: float, points: int, interpolation: str = "hermite"
    ) -> None:
        tables = cached_arrays(
            "fast_hand", (model, low_pa, high_pa, points, interpolation),
            lambda: _tabulate(model, low_pa, high_pa, points, interpolation),
        )  # fmt: skip
        self.model = model
        self.points = points
        self._coefficients = tables["coefficients"]  # (N-1, 12, 3, 4)
        first, step = tables["first_pa"], tables["step_pa"]
        # Flat layouts for np.take, row = interval * columns + column, polynomial order last.
        intervals = points - 1
        self._rows = np.ascontiguousarray(self._coefficients).reshape(intervals * 12, 3, 4)
        self._rows_distal = np.ascontiguousarray(self._coefficients[:, _D, :1, :]).reshape(intervals * 5, 1, 4)
        self._columns = {12: np.arange(12), 5: np.arange(5)}
        self._powers = np.arange(4.0)
        self._f_a = model.finger.actuation_fraction
        self._leak = model.finger.coupling * self._f_a
        self._rest = model.rest_angle_rad
        self._first_pa, self._inverse_step = first, 1.0 / step
        self._first_distal_pa, self._inverse_step_distal = first[_D], 1.0 / step[_D]
        self._intervals = intervals
        self._segments = _SegmentTables(
            model, tables["volume_low_rad"], tables["volume_step_rad"], tables["volume_m3"], tables["segment_slopes"]
        )

    def _evaluate(
        self, table: np.ndarray, pressure: np.ndarray, first_pa: np.ndarray, inverse_step: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(outputs (C, K), outside (C,)) of a flat table at one pressure per column, on each
        column's grid (first node, 1 / step)."""
        columns = len(pressure)
        u = (pressure - first_pa) * inverse_step
        clipped = np.minimum(np.maximum(u, 0.0), self._intervals)
        index = np.minimum(clipped.astype(np.intp), self._intervals - 1)
        powers = (clipped - index)[:, None] ** self._powers  # (C, 4): 1, s, s^2, s^3
        rows = table.take(index * columns + self._columns[columns], axis=0)  # (C, K, 4)
        return np.matmul(rows, powers[:, :, None])[:, :, 0], clipped != u

    def angles(self, pressure_pa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(joint angles (12,), outside-the-table flags (12,)) for 12 chamber pressures, contract order."""
        pressure = np.asarray(pressure_pa, dtype=np.float64)
        if pressure.shape != (12,) or not np.isfinite(pressure).all():
            raise ValueError(f"FastHand.angles takes 12 finite chamber pressures, got {pressure!r}")
        line = pressure[_ORDER]
        effective = line.copy()
        effective[_P] *= self._f_a
        effective[_P] += (1 - self._f_a) * line[_D]
        out, outside = self._evaluate(self._rows, effective, self._first_pa, self._inverse_step)  # beta, V', kappa
        shift = self._leak * line[_P] * out[_P, 1] / out[_D, 1]
        distal, outside_d = self._evaluate(
            self._rows_distal,
            line[_D] + shift * (1 - out[_D, 2] * shift),
            self._first_distal_pa,
            self._inverse_step_distal,
        )
        beta = out[:, 0]
        beta[_D] = distal[:, 0]
        outside[_D] |= outside_d
        return self._rest + beta[_TO_JOINTS], outside[_TO_JOINTS]

    def line_volumes(self, angle_rad: np.ndarray) -> np.ndarray:
        """Gas volume behind each of the 12 channels at the given joint angles, m^3 (contract order)."""
        return self._segments.line_volumes(np.asarray(angle_rad, dtype=np.float64)[_ORDER] - self._rest[_ORDER])[
            _TO_JOINTS
        ]

    def held_moments_nm(self, pressure_pa: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
        """``HandModel.held_moments_nm`` from tables: the moment each actuator exerts on whatever
        holds its joint at ``angle_rad`` (..., 12) under ``pressure_pa`` (12,), contract order."""
        beta = np.asarray(angle_rad, dtype=np.float64)[..., _ORDER] - self._rest[_ORDER]
        line = np.broadcast_to(np.asarray(pressure_pa, dtype=np.float64)[_ORDER], beta.shape)
        return self._segments.held_moments(line, beta)[..., _TO_JOINTS]


def _segment_table(
    model: HandModel, beta_range: np.ndarray, points: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(first angle, step, segment volumes (N, 12), slopes (N, 12, 2): V' and U') on a uniform
    angle grid per internal column, with its travel stops (where U' kinks) on nodes."""
    low, high = beta_range[0] - 0.05, beta_range[1] + 0.05  # a margin for lagging or overshooting joints
    banks = _banks(model)
    stops = np.concatenate([np.stack([bank.stop_low, bank.stop_high], axis=-1) for _, bank in banks])  # (12, 2)
    first, step = np.array(
        [
            kink_aligned_grid(lo, hi, points, sorted(s for s in column if lo < s < hi))
            for lo, hi, column in zip(low, high, stops, strict=True)
        ]
    ).T
    beta = first + step * np.arange(points)[:, None]  # (N, 12)
    volume = np.empty_like(beta)
    slopes = np.empty((*beta.shape, 2))
    for columns, bank in banks:
        volume[:, columns] = bank.volume(beta[:, columns])
        slopes[:, columns] = np.stack(bank.slopes(beta[:, columns]), axis=-1)
    return first, step, volume, slopes


class _SegmentTables:
    """Segment volume V(beta) and its slopes V'(beta), U'(beta) per internal column on a uniform
    angle grid, linearly interpolated: the line volumes and the moments of held joints."""

    def __init__(
        self, model: HandModel, low_rad: np.ndarray, step_rad: np.ndarray, volume_m3: np.ndarray, slopes: np.ndarray
    ) -> None:
        self._low, self._step = low_rad, step_rad
        self._values = np.concatenate([volume_m3[..., None], slopes], axis=-1)  # (N, 12, 3)
        self._columns = np.arange(12)
        self._f_a = model.finger.actuation_fraction
        self._leak = model.finger.coupling * self._f_a

    def _at(self, beta: np.ndarray) -> np.ndarray:
        """(..., 12, 3): V, V', U' of each internal column at ``beta`` (..., 12)."""
        u = np.minimum(np.maximum((beta - self._low) / self._step, 0.0), len(self._values) - 1.0)
        index = np.minimum(u.astype(np.intp), len(self._values) - 2)
        s = (u - index)[..., None]
        below = self._values[index, self._columns]
        return below + s * (self._values[index + 1, self._columns] - below)

    def line_volumes(self, beta: np.ndarray) -> np.ndarray:
        segment = self._at(beta)[..., 0]
        line = segment.copy()
        line[..., _P] = self._f_a * segment[..., _P]
        line[..., _D] += (1 - self._f_a) * segment[..., _P]
        return line

    def held_moments(self, line_pa: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """``HandModel.held_moments_nm`` from the tables, internal columns (..., 12)."""
        at = self._at(beta)
        pressure = line_pa.copy()
        pressure[..., _P] = self._f_a * line_pa[..., _P] + (1 - self._f_a) * line_pa[..., _D]
        moment = pressure * at[..., 1] - at[..., 2]
        moment[..., _D] += self._leak * line_pa[..., _P] * at[..., _P, 1]
        return moment
