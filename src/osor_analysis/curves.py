"""Pressure-angle curves of a recording, loading and unloading apart, with the model's beside them.

In the manner of the paper's Fig. 7-8: a joint's angle against its own chamber's pressure. A
sample is on the loading branch while its chamber's pressure last moved up (by more than
``DIRECTION_BAND_PA``: sensor noise does not flip the branch), on the unloading branch while it
last moved down. Each branch is averaged in ``BIN_WIDTH_PA`` pressure bins (bins with fewer than
``MIN_SAMPLES`` samples are left out). The model's curve is the AOB model's equilibrium at each
bin's mean pressures of the chambers that set the joint (``layout.coupled_chambers``), taken
through the model's hysteresis operator along the recorded pressures: what the model says the hand
should have done under the same pressures.
The samples include the motion between holds, so the recorded loop is the quasi-static loop
widened by the hand's lag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_actuator import HandModel
from osor_actuator.hysteresis import PlayHysteresis, play_series
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, NUM_CHAMBERS, coupled_chambers

from .recorded import RecordedHand

BIN_WIDTH_PA = 5e3
DIRECTION_BAND_PA = 2e3
MIN_SAMPLES = 5
LOADING, UNLOADING = 1, -1


@dataclass(frozen=True)
class Branch:
    pressure_pa: np.ndarray  # (b,) bin centres with enough samples
    angle_rad: np.ndarray  # (b,) recorded mean
    angle_std_rad: np.ndarray  # (b,) recorded spread
    model_angle_rad: np.ndarray  # (b,)
    samples: np.ndarray  # (b,)


@dataclass(frozen=True)
class JointCurve:
    joint: str
    loading: Branch
    unloading: Branch

    @property
    def hysteresis_rad(self) -> float:
        """The widest gap between the branches at a pressure both reach (NaN if none)."""
        common, a, b = np.intersect1d(self.loading.pressure_pa, self.unloading.pressure_pa, return_indices=True)
        if common.size == 0:
            return float("nan")
        return float(np.max(np.abs(self.unloading.angle_rad[b] - self.loading.angle_rad[a])))

    @property
    def model_rms_rad(self) -> float:
        """RMS of recorded minus model over both branches' bins (NaN without bins)."""
        error = np.concatenate(
            [
                self.loading.angle_rad - self.loading.model_angle_rad,
                self.unloading.angle_rad - self.unloading.model_angle_rad,
            ]
        )
        return float(np.sqrt(np.mean(error**2))) if error.size else float("nan")


def directions(pressure_pa: np.ndarray, band_pa: float = DIRECTION_BAND_PA) -> np.ndarray:
    """+1 where the pressure last moved up by more than ``band_pa``, -1 where down (int8, (n,)).

    The samples before the first such move count as loading (a recording starts vented). This is
    the direction of a play operator of half-width ``band_pa / 2`` that starts as if loaded: it
    turns down once the pressure falls ``band_pa`` below its highest since the last turn, and up
    once it rises ``band_pa`` above its lowest."""
    p = np.asarray(pressure_pa, dtype=np.float64)
    if not p.size:
        return np.zeros(0, dtype=np.int8)
    half = np.array([band_pa / 2])
    output = play_series(p[:, None], half, np.array([[p[0] - half[0]]]))[:, 0, 0]
    step = np.sign(np.diff(output, prepend=output[0]))
    moved = np.flatnonzero(step)
    last = np.zeros(p.size, dtype=np.intp)  # index of the latest move at or before each sample
    last[moved] = moved
    np.maximum.accumulate(last, out=last)
    out = np.where(step[last] < 0, UNLOADING, LOADING).astype(np.int8)
    return out


def effective_pressures(pressure_pa: np.ndarray, hysteresis: PlayHysteresis, chambers: list[int]) -> np.ndarray:
    """(n, 12) the model's effective pressures along a recorded pressure series, for ``chambers``
    (the other columns 0)."""
    effective = np.zeros_like(pressure_pa)
    if chambers:
        operator = PlayHysteresis(hysteresis.thresholds, hysteresis.weights, hysteresis.fade_pa, len(chambers))
        effective[:, chambers] = operator.series(pressure_pa[:, chambers])
    return effective


def joint_curves(
    hand: RecordedHand, joints: list[int], model: HandModel, hysteresis: PlayHysteresis, joint_names: list[str]
) -> list[JointCurve]:
    """The curves of ``joints`` (contract indices; joint i is moved by chamber i)."""
    pressure = hand.pressure_pa
    finite = np.isfinite(pressure.values).all(axis=1)
    time_s, values = pressure.time_s[finite], pressure.values[finite]
    angle = hand.angle_rad.at(time_s)
    chambers = sorted({c for j in joints for c in coupled_chambers(j)})
    effective = effective_pressures(values, hysteresis, chambers)
    edges_low = DEFAULT_MIN_PRESSURE_PA - BIN_WIDTH_PA / 2
    bins = np.floor((values - edges_low) / BIN_WIDTH_PA).astype(np.int64)
    bin_count = int(np.ceil((DEFAULT_MAX_PRESSURE_PA - edges_low) / BIN_WIDTH_PA)) + 1
    curves = []
    for j in joints:
        direction = directions(values[:, j])
        usable = np.isfinite(angle[:, j]) & (bins[:, j] >= 0) & (bins[:, j] < bin_count)
        branches = []
        for sign in (LOADING, UNLOADING):
            take = usable & (direction == sign)
            branches.append(
                _branch(
                    bins[take, j],
                    angle[take, j],
                    effective[take],
                    bin_count=bin_count,
                    edges_low=edges_low,
                    model=model,
                    joint=j,
                )
            )
        curves.append(JointCurve(joint_names[j], *branches))
    return curves


def _branch(
    bins: np.ndarray,
    angle: np.ndarray,
    effective: np.ndarray,
    *,
    bin_count: int,
    edges_low: float,
    model: HandModel,
    joint: int,
) -> Branch:
    counts = np.bincount(bins, minlength=bin_count)
    kept = np.flatnonzero(counts >= MIN_SAMPLES)
    n = counts[kept]
    mean = np.bincount(bins, angle, bin_count)[kept] / n
    spread = np.sqrt(np.maximum(np.bincount(bins, angle**2, bin_count)[kept] / n - mean**2, 0.0))
    mean_effective = np.stack(
        [np.bincount(bins, effective[:, c], bin_count)[kept] / n for c in range(NUM_CHAMBERS)], axis=1
    )
    model_angle = model.equilibrium(mean_effective).angle_rad[:, joint] if kept.size else np.zeros(0)
    centres = edges_low + (kept + 0.5) * BIN_WIDTH_PA
    return Branch(centres, mean, spread, model_angle, n)
