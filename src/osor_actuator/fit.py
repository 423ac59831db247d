"""Fitting a printed hand's actuator parameters to measured pressures and joint angles.

Each joint's quasi-static equilibrium (hand.py) is linear in everything but its rest angle once the
nominal model gives the segment's volume slope V'(beta) and elastic slope U'(beta) at the measured
angle. With the stiffness factor s on the modulus, the closing factor c below beta = 0 and the
hysteresis factor h on each chamber's play-operator offset D (effective pressure p + h D):

    palm:      (p + h D) V'                                = (s [beta >= 0] + s c [beta < 0]) U' + k_pass beta
    proximal:  (f_a (p_p + h_p D_p) + (1 - f_a)(p_d + h_d D_d)) V_D' = (same form) U_D'
    distal:    (p_d + h_d D_d) V_S' + chi f_a (p_p + h_p D_p) V_D'   = (same form) U_S'

so for a candidate rest angle, (s, s c, h) follow from a linear least-squares problem (a finger's two
joints together: they share both chambers' h), and the rest angles from a coarse-to-fine search
over that problem's residual (variable projection). A finger's normal equations are a sum of a
proximal part that depends only on the proximal rest angle and a distal part that depends only on
the distal one (the small coupling leak is taken at the nominal rest), so the search over both is
a sum of two one-dimensional tables. Rows are divided by the segment's rest stiffness, which puts
the residual in radians. A weak prior holds each factor at its nominal value where the data say
nothing (a chamber that never reached vacuum tells nothing of its closing factor). Samples
within ``STOP_MARGIN_RAD`` of a palm's travel stop are left out: there the stop, not the chamber,
holds the joint.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from osor_msgs_py.layout import JOINT_NAMES, NUM_JOINTS

from .calibration import PARAMETER_RANGES, ActuatorCalibration
from .chamber import ChamberBank
from .hand import DISTAL, PALMS, PROXIMAL, HandModel
from .hysteresis import PlayHysteresis
from .model_config import load_hand_model, load_hysteresis
from .slopes import SlopeTable

#: Rest-angle search: half-widths and points of each refinement level.
SEARCH_LEVELS: tuple[tuple[float, int], ...] = ((np.deg2rad(8.0), 33), (np.deg2rad(0.6), 25), (np.deg2rad(0.06), 25))
#: How strongly a factor is held at its nominal value (rad of residual per unit of factor).
PRIOR_WEIGHT = 0.02
STOP_MARGIN_RAD = np.deg2rad(3.0)
#: A palm whose effective pressure is this close to 0 Pa is vented: at its rest angle.
VENTED_PA = 1e3
#: The longest lag of the measured angles behind the pressures the fit looks for, in samples.
MAX_LAG_SAMPLES = 12
#: The models' angles are compared with the measured ones at most at this many samples.
COMPARED_SAMPLES = 400
#: A joint needs this many measured samples, this many of them flexed by more than FLEXED_RAD.
MIN_SAMPLES = 100
MIN_FLEXED_SAMPLES = 25
FLEXED_RAD = np.deg2rad(2.0)
#: The largest hysteresis factor the play operator accepts, with this much of its margin kept.
HYSTERESIS_MARGIN_KEPT = 0.02


class CalibrationError(ValueError):
    """Data that cannot calibrate the hand: too short, or joints never measured or never moved."""


@dataclass(frozen=True)
class ActuatorFit:
    calibration: ActuatorCalibration
    lag_samples: int  # the angles were paired with the pressures this many samples earlier
    nominal_rms_rad: np.ndarray  # (12,) the nominal model's angles against the measured ones
    fitted_rms_rad: np.ndarray  # (12,) the fitted model's

    def summary(self) -> str:
        """One line per joint: fitted values and the model error before and after."""
        c = self.calibration
        lines = [
            f"{'joint':<16}{'rest deg':>9}{'stiffness':>10}{'closing':>9}{'hysteresis':>11}"
            f"{'error deg: nominal':>20}{'fitted':>8}"
        ]
        for j, name in enumerate(JOINT_NAMES):
            lines.append(
                f"{name:<16}{np.rad2deg(c.rest_angle_rad[j]):9.2f}{c.stiffness_factor[j]:10.3f}"
                f"{c.closing_factor[j]:9.3f}{c.hysteresis_factor[j]:11.2f}"
                f"{np.rad2deg(self.nominal_rms_rad[j]):20.2f}{np.rad2deg(self.fitted_rms_rad[j]):8.2f}"
            )
        lines.append(f"angles paired with the pressures {self.lag_samples} samples earlier (the joints' lag)")
        return "\n".join(lines)

    def paired(self, pressure_pa: np.ndarray, angle_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The samples as the fit paired them: each angle with the pressures ``lag_samples`` earlier."""
        return _pair(self.lag_samples, pressure_pa, angle_rad)


def fit_actuators(pressure_pa: np.ndarray, angle_rad: np.ndarray, directory: Path | None = None) -> ActuatorFit:
    """Fit the 12 joints to samples (n, 12) of measured chamber pressures (gauge, Pa) and joint
    angles (rad; NaN where a joint was not measured) of a sweep, evenly spaced in time; the nominal
    model comes from ``directory``'s actuators.yaml. CalibrationError names the joints the data
    cannot fit."""
    pressure = np.asarray(pressure_pa, dtype=np.float64)
    angle = np.asarray(angle_rad, dtype=np.float64)
    if pressure.ndim != 2 or pressure.shape[1] != NUM_JOINTS or angle.shape != pressure.shape:
        raise CalibrationError(f"expected pressures and angles of shape (n, 12), got {pressure.shape}, {angle.shape}")
    known = np.isfinite(pressure).all(axis=1)
    pressure, angle = pressure[known], angle[known]
    model, hysteresis = load_hand_model(directory), load_hysteresis(directory)
    _check_coverage(angle, model.rest_angle_rad)
    offset = _hysteresis_offset(hysteresis, pressure)
    tables = _Tables(model)
    palm_beta = model.palm.solve(pressure[:, PALMS] + offset[:, PALMS], np.zeros((len(pressure), 2))).beta_rad

    def problems(lag: int) -> tuple[_FingerProblem, _PalmProblem]:
        paired_pressure, paired_angle = _pair(lag, pressure, angle)
        data = _Paired(paired_pressure, offset[: len(offset) - lag], paired_angle)
        return _FingerProblem(model, tables, data), _PalmProblem(model, tables, data, palm_beta[: len(palm_beta) - lag])

    lag = _best_lag(problems, model.rest_angle_rad)
    finger, palm = problems(lag)
    rest = model.rest_angle_rad.copy()
    factors = np.ones((NUM_JOINTS, 3))  # stiffness, stiffness x closing, hysteresis
    rest[PROXIMAL], rest[DISTAL], factors[PROXIMAL], factors[DISTAL] = finger.solve()
    rest[PALMS], factors[PALMS] = palm.solve()
    calibration = ActuatorCalibration(
        rest_angle_rad=rest,
        stiffness_factor=factors[:, 0],
        closing_factor=factors[:, 1] / factors[:, 0],
        hysteresis_factor=np.clip(factors[:, 2], 0.0, _largest_hysteresis_factor(hysteresis)),
    )
    _check_plausible(calibration)
    fitted_model = load_hand_model(directory, calibration=calibration)
    fitted_hysteresis = load_hysteresis(directory, calibration=calibration)
    paired_pressure, paired_angle = _pair(lag, pressure, angle)
    return ActuatorFit(
        calibration,
        lag,
        _forward_rms(model, hysteresis, paired_pressure, paired_angle),
        _forward_rms(fitted_model, fitted_hysteresis, paired_pressure, paired_angle),
    )


def _pair(lag: int, pressure: np.ndarray, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each angle with the pressures ``lag`` samples earlier."""
    return pressure[: len(pressure) - lag], angle[lag:]


def _best_lag(problems: Callable[[int], tuple[_FingerProblem, _PalmProblem]], rest_rad: np.ndarray) -> int:
    """The lag (samples) of the angles behind the pressures that the nominal rest angles fit best."""
    costs = []
    for lag in range(MAX_LAG_SAMPLES + 1):
        finger, palm = problems(lag)
        rows = len(palm.q)
        total = (
            finger.cost([rest_rad[PROXIMAL][None], rest_rad[DISTAL][None]]).sum()
            + palm.cost([rest_rad[PALMS][None]]).sum()
        )
        costs.append(total / rows)
    return int(np.argmin(costs))


def predicted_angles(
    model: HandModel, hysteresis: PlayHysteresis, pressure_pa: np.ndarray, samples: np.ndarray | None = None
) -> np.ndarray:
    """The model's quasi-static angles along measured pressures (n, 12), hysteresis included (its
    memory runs over every sample), at the ``samples`` indices (default all)."""
    hysteresis.reset(pressure_pa[0])
    effective = hysteresis.series(pressure_pa)
    return model.equilibrium(effective if samples is None else effective[samples]).angle_rad


def compared_samples(count: int) -> np.ndarray:
    """Evenly spaced indices, at most COMPARED_SAMPLES, where models are compared with the data."""
    return np.unique(np.linspace(0, count - 1, min(count, COMPARED_SAMPLES)).round().astype(np.intp))


def _forward_rms(model: HandModel, hysteresis: PlayHysteresis, pressure: np.ndarray, angle: np.ndarray) -> np.ndarray:
    samples = compared_samples(len(pressure))
    error = predicted_angles(model, hysteresis, pressure, samples) - angle[samples]
    return np.sqrt(np.nanmean(error**2, axis=0))


def _check_coverage(angle: np.ndarray, rest_rad: np.ndarray) -> None:
    measured = np.isfinite(angle)
    beta = np.where(measured, angle - rest_rad, 0.0)
    count = measured.sum(axis=0)
    lacking = [
        f"{JOINT_NAMES[j]} ({count[j]} measured)"
        for j in range(NUM_JOINTS)
        if count[j] < MIN_SAMPLES or np.count_nonzero(beta[:, j] > FLEXED_RAD) < MIN_FLEXED_SAMPLES
    ]
    if lacking:
        raise CalibrationError(
            f"the sweep did not measure or move these joints enough to fit them (at least {MIN_SAMPLES} "
            f"samples, {MIN_FLEXED_SAMPLES} of them flexed): {', '.join(lacking)}"
        )


def _check_plausible(calibration: ActuatorCalibration) -> None:
    """Values a calibration file could not hold mean the data did not determine them."""
    columns = {
        "stiffness_factor": calibration.stiffness_factor,
        "closing_factor": calibration.closing_factor,
    }
    wrong = [
        f"{JOINT_NAMES[j]} {key} {values[j]:.3g} (valid {PARAMETER_RANGES[key][0]}..{PARAMETER_RANGES[key][1]})"
        for key, values in columns.items()
        for j in np.flatnonzero(~((values >= PARAMETER_RANGES[key][0]) & (values <= PARAMETER_RANGES[key][1])))
    ]
    if wrong:
        raise CalibrationError(f"the sweep does not determine these joints' parameters: {', '.join(wrong)}")


def _hysteresis_offset(hysteresis: PlayHysteresis, pressure: np.ndarray) -> np.ndarray:
    """D: the nominal operator's effective pressure minus the pressure, (n, 12)."""
    hysteresis.reset(pressure[0])
    return hysteresis.series(pressure) - pressure


def _largest_hysteresis_factor(hysteresis: PlayHysteresis) -> float:
    """The weight factor at which the operator keeps HYSTERESIS_MARGIN_KEPT of its monotonicity margin."""
    used = np.max(np.sum(hysteresis.weights * hysteresis.thresholds, axis=-1) / hysteresis.fade_pa)
    used += np.max(np.sum(hysteresis.weights, axis=-1))
    return float((1.0 - HYSTERESIS_MARGIN_KEPT) / used)


def _rows(elastic: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The stiffness and closing columns: U' on the opening side, U' on the closing side."""
    return np.where(beta >= 0, elastic, 0.0), np.where(beta < 0, elastic, 0.0)


def _normal(columns: list[np.ndarray], target: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, ...]:
    """(X^T X, X^T y, y^T y) over the sample axis (-2), rows scaled by ``weight`` (NaN rows dropped)."""
    usable = np.isfinite(target) & np.all([np.isfinite(c) for c in columns], axis=0)
    x = np.stack([np.where(usable, c, 0.0) for c in columns], axis=-1) * weight[..., None]
    y = np.where(usable, target, 0.0) * weight
    return np.einsum("...nca,...ncb->...cab", x, x), np.einsum("...nca,...nc->...ca", x, y), np.sum(y * y, axis=-2)


def _search(cost: Callable[[list[np.ndarray]], np.ndarray], nominal: np.ndarray, dims: int) -> np.ndarray:
    """Rest angles (dims, C) minimising ``cost(candidates)``, coarse to fine around ``nominal``.

    ``cost`` takes a list of ``dims`` arrays (G, C) of candidates and returns (G,) * dims + (C,)."""
    centre = nominal.copy()
    for half_width, points in SEARCH_LEVELS:
        grid = np.linspace(-half_width, half_width, points)[:, None]
        values = cost([grid + centre[d] for d in range(dims)])
        flat = values.reshape(-1, values.shape[-1])
        best = np.unravel_index(np.argmin(flat, axis=0), values.shape[:-1])
        centre = np.stack([grid[best[d], 0] + centre[d] for d in range(dims)])
    return centre


def _prior(closing: list[np.ndarray], hysteresis_columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Prior rows R theta = r (C, k, k), (C, k): each segment's stiffness factor 1 and its closing
    factor the nominal c0 (s c - c0 s = 0, linear in the unknowns), each hysteresis factor 1."""
    count = closing[0].size
    k = 2 * len(closing) + hysteresis_columns
    rows, target = np.zeros((count, k, k)), np.zeros((count, k))
    for segment, c0 in enumerate(closing):
        a, b = 2 * segment, 2 * segment + 1
        rows[:, a, a], target[:, a] = 1.0, 1.0
        rows[:, b, b], rows[:, b, a] = 1.0, -c0
    for h in range(2 * len(closing), k):
        rows[:, h, h], target[:, h] = 1.0, 1.0
    return rows, target


def _solve(gram: np.ndarray, moment: np.ndarray, prior: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Factors and residual cost (less the constant y^T y) with the prior rows, weighted by
    PRIOR_WEIGHT, added to the normal equations."""
    rows, target = prior
    weight = PRIOR_WEIGHT**2
    gram = gram + weight * np.einsum("...ja,...jb->...ab", rows, rows)
    moment = moment + weight * np.einsum("...ja,...j->...a", rows, target)
    theta = np.linalg.solve(gram, moment[..., None])[..., 0]
    return theta, -np.einsum("...a,...a->...", theta, moment)


@dataclass(frozen=True)
class _Paired:
    """Pressures, hysteresis offsets and the angles paired with them, (n, 12) each."""

    pressure: np.ndarray
    offset: np.ndarray
    angle: np.ndarray


class _ElasticSlopes:
    """(V', U'_el) of a bank's segments, tabulated: the elastic slope at the nominal modulus and
    without the closing factor (the passive spring is not part of it; the search evaluates them
    at tens of candidate rest angles for every sample)."""

    def __init__(self, bank: ChamberBank) -> None:
        self.bank, self.table = bank, SlopeTable(bank)

    def __call__(self, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        volume, energy = self.table(beta)
        closing = np.where(beta < 0, self.bank.closing_factor, 1.0)
        return volume, (energy - self.bank.passive_stiffness * beta) / closing


class _Tables:
    def __init__(self, model: HandModel) -> None:
        self.proximal, self.distal, self.palm = (_ElasticSlopes(b) for b in (model.proximal, model.distal, model.palm))


class _FingerProblem:
    """The five fingers: unknowns (s_D, s_D c_D, s_S, s_S c_S, h_p, h_d) and the two rest angles."""

    def __init__(self, model: HandModel, tables: _Tables, data: _Paired) -> None:
        self.model, self.tables = model, tables
        f_a, chi = model.finger.actuation_fraction, model.finger.coupling
        self.p_p, self.p_d = data.pressure[:, PROXIMAL], data.pressure[:, DISTAL]
        self.d_p, self.d_d = data.offset[:, PROXIMAL], data.offset[:, DISTAL]
        self.q_p, self.q_d = data.angle[:, PROXIMAL], data.angle[:, DISTAL]
        # The leak onto the distal segment, at the nominal proximal rest angle.
        self.leak = chi * f_a * tables.proximal(self.q_p - model.rest_angle_rad[PROXIMAL])[0]
        self.f_a = f_a
        self.w_p, self.w_d = 1.0 / model.proximal.rest_stiffness, 1.0 / model.distal.rest_stiffness
        self.prior = _prior([model.proximal.closing_factor, model.distal.closing_factor], hysteresis_columns=2)

    def proximal_normal(self, rest: np.ndarray) -> tuple[np.ndarray, ...]:
        beta = self.q_p[None] - rest[:, None]  # (G, n, 5); NaN where not measured
        volume, elastic = self.tables.proximal(beta)
        opening, closing = _rows(elastic, beta)
        zero = np.zeros_like(beta)
        hyst_p, hyst_d = -self.f_a * self.d_p * volume, -(1 - self.f_a) * self.d_d * volume
        target = (self.f_a * self.p_p + (1 - self.f_a) * self.p_d) * volume
        return _normal([opening, closing, zero, zero, hyst_p, hyst_d], target, np.broadcast_to(self.w_p, beta.shape))

    def distal_normal(self, rest: np.ndarray) -> tuple[np.ndarray, ...]:
        beta = self.q_d[None] - rest[:, None]
        volume, elastic = self.tables.distal(beta)
        opening, closing = _rows(elastic, beta)
        zero = np.zeros_like(beta)
        hyst_p, hyst_d = -self.leak * self.d_p + zero, -self.d_d * volume
        target = self.p_d * volume + self.leak * self.p_p
        return _normal([zero, zero, opening, closing, hyst_p, hyst_d], target, np.broadcast_to(self.w_d, beta.shape))

    def cost(self, candidates: list[np.ndarray]) -> np.ndarray:
        """Residual (G, G, 5) of every pair of proximal (G, 5) and distal (G, 5) rest angles."""
        gp, mp, yp = self.proximal_normal(candidates[0])
        gd, md, yd = self.distal_normal(candidates[1])
        _, residual = _solve(gp[:, None] + gd[None, :], mp[:, None] + md[None, :], self.prior)
        return yp[:, None] + yd[None, :] + residual

    def solve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        nominal = np.stack([self.model.rest_angle_rad[PROXIMAL], self.model.rest_angle_rad[DISTAL]])
        rest = _search(self.cost, nominal, dims=2)
        gp, mp, _ = self.proximal_normal(rest[0][None])
        gd, md, _ = self.distal_normal(rest[1][None])
        theta, _ = _solve(gp[0] + gd[0], mp[0] + md[0], self.prior)
        proximal = np.stack([theta[:, 0], theta[:, 1], theta[:, 4]], axis=-1)
        distal = np.stack([theta[:, 2], theta[:, 3], theta[:, 5]], axis=-1)
        return rest[0], rest[1], proximal, distal


class _PalmProblem:
    """The two palms: unknowns (s, s c, h) and the rest angle."""

    def __init__(self, model: HandModel, tables: _Tables, data: _Paired, nominal_beta: np.ndarray) -> None:
        self.bank, self.slopes = model.palm, tables.palm
        self.rest = model.rest_angle_rad[PALMS]
        self.p, self.d, self.q = data.pressure[:, PALMS], data.offset[:, PALMS], data.angle[:, PALMS]
        self.weight = 1.0 / self.bank.rest_stiffness
        self.prior = _prior([self.bank.closing_factor], hysteresis_columns=1)
        # Where the nominal model puts a palm near a travel stop, the stop holds it; but a vented
        # palm rests at its rest angle, whatever stop lies close (the left palm's is 2 deg below).
        # The same samples for every candidate rest angle: a candidate must not win by leaving
        # samples out.
        self.vented = np.abs(data.pressure[:, PALMS] + data.offset[:, PALMS]) < VENTED_PA
        self.near_stop = (nominal_beta > self.bank.stop_high - STOP_MARGIN_RAD) | (
            (nominal_beta < self.bank.stop_low + STOP_MARGIN_RAD) & ~self.vented
        )
        usable = np.count_nonzero(~self.near_stop & ~self.vented & np.isfinite(self.q), axis=0)
        lacking = [f"{JOINT_NAMES[j]} ({n})" for j, n in zip(PALMS, usable, strict=True) if n < MIN_FLEXED_SAMPLES]
        if lacking:
            raise CalibrationError(
                f"too few measured, pressurised samples away from the travel stops (at least "
                f"{MIN_FLEXED_SAMPLES}; a slower sweep gives more): {', '.join(lacking)}"
            )

    def normal(self, rest: np.ndarray) -> tuple[np.ndarray, ...]:
        beta = np.where(self.near_stop, np.nan, self.q[None] - rest[:, None])
        volume, elastic = self.slopes(beta)
        # A vented palm's angle only pins its rest angle: its rows say nothing of the closing side.
        opening = np.where((beta >= 0) | self.vented, elastic, 0.0)
        closing = np.where((beta < 0) & ~self.vented, elastic, 0.0)
        target = self.p * volume - self.bank.passive_stiffness * beta
        return _normal([opening, closing, -self.d * volume], target, np.broadcast_to(self.weight, beta.shape))

    def cost(self, candidates: list[np.ndarray]) -> np.ndarray:
        gram, moment, yy = self.normal(candidates[0])
        return yy + _solve(gram, moment, self.prior)[1]

    def solve(self) -> tuple[np.ndarray, np.ndarray]:
        rest = _search(self.cost, self.rest[None], dims=1)[0]
        gram, moment, _ = self.normal(rest[None])
        theta, _ = _solve(gram[0], moment[0], self.prior)
        return rest, theta
