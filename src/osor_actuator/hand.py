"""The hand's 12 chambers composed from AOB banks: 5 AOB-H fingers and 2 palm AOB-S actuators.

A finger is an AOB-D segment (proximal joint) in series with an AOB-S segment (distal joint)
(aob_model.md section 7). Its proximal chamber is the AOB-D actuation chamber; its distal line feeds
the AOB-S and the AOB-D ventilation chamber, so:

    r_D = (f_a p_prox + (1 - f_a) p_dist) V_D'(b_D) - U_D'(b_D) + M_D = 0
    r_S = p_dist V_S'(b_S) - U_S'(b_S) + chi f_a p_prox V_D'(b_D) + M_S = 0

solved D first, then S. Joint angle = rest angle (printed pre-bend) + beta. Arrays are (..., 12)
in contract order (osor_msgs_py.layout).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from osor_msgs_py.layout import CHAMBER_NAMES, FINGERS, JOINT_NAMES, joint_index

from .chamber import ChamberBank

PROXIMAL = np.array([joint_index(f"{finger}_proximal") for finger in FINGERS])
DISTAL = np.array([joint_index(f"{finger}_distal") for finger in FINGERS])
PALMS = np.array([joint_index("left_palm"), joint_index("right_palm")])


@dataclass(frozen=True)
class HandSolution:
    """Quasi-static joint angles and which chambers' pressures lay beyond their model bracket."""

    angle_rad: np.ndarray
    saturated: np.ndarray


@dataclass(frozen=True)
class FingerMechanics:
    """What couples the two segments of a finger, and its planar link lengths."""

    actuation_fraction: float  # f_a: actuation chamber's share of the AOB-D volume
    coupling: float  # chi: proximal pressure's moment leak onto the distal segment
    proximal_link_m: float  # proximal pivot -> distal pivot
    distal_link_m: float  # distal pivot -> fingertip


class HandModel:
    """Exact (reference) quasi-static model of the whole hand."""

    def __init__(
        self,
        proximal: ChamberBank,
        distal: ChamberBank,
        palm: ChamberBank,
        *,
        finger: FingerMechanics,
        rest_angle_rad: np.ndarray,
        palm_contact_lever_m: float,
    ) -> None:
        if (proximal.size, distal.size, palm.size) != (len(FINGERS), len(FINGERS), 2):
            raise ValueError("a hand has 5 proximal, 5 distal and 2 palm chambers")
        self.proximal, self.distal, self.palm = proximal, distal, palm
        self.independent = ChamberBank.concatenate([proximal, palm])  # solved together, before the distal
        self.finger = finger
        self.rest_angle_rad = np.asarray(rest_angle_rad, dtype=np.float64)
        self.palm_contact_lever_m = palm_contact_lever_m

    def _split(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        values = np.asarray(values, dtype=np.float64)
        return values[..., PROXIMAL], values[..., DISTAL], values[..., PALMS]

    def proximal_pressure(self, pressure_pa: np.ndarray) -> np.ndarray:
        """Generalised pressure on each AOB-D segment, (..., 5)."""
        p_prox, p_dist, _ = self._split(pressure_pa)
        f_a = self.finger.actuation_fraction
        return f_a * p_prox + (1 - f_a) * p_dist

    def equilibrium(self, pressure_pa: np.ndarray, moment_nm: np.ndarray | float = 0.0) -> HandSolution:
        """Exact equilibrium angles for 12 chamber pressures and external joint moments."""
        pressure = _twelve_finite(pressure_pa, CHAMBER_NAMES, "pressure")
        moment = _twelve_finite(
            np.broadcast_to(np.asarray(moment_nm, dtype=np.float64), pressure.shape), JOINT_NAMES, "moment"
        )
        p_prox, p_dist, p_palm = self._split(pressure)
        m_prox, m_dist, m_palm = self._split(moment)
        # Proximal and palm segments do not depend on each other: one solve. Then the distal ones,
        # which feel the proximal pressure's leak moment.
        first = self.independent.solve(
            np.concatenate([self.proximal_pressure(pressure), p_palm], axis=-1),
            np.concatenate([m_prox, m_palm], axis=-1),
        )
        b_prox = first.beta_rad[..., :5]
        leak = self.finger.coupling * self.finger.actuation_fraction * p_prox * self.proximal.volume_slope(b_prox)
        distal = self.distal.solve(p_dist, m_dist + leak)
        first_saturated = first.saturated_open | first.saturated_closed
        beta = np.empty(pressure.shape)
        saturated = np.empty(pressure.shape, dtype=bool)
        beta[..., PROXIMAL], beta[..., PALMS], beta[..., DISTAL] = b_prox, first.beta_rad[..., 5:], distal.beta_rad
        saturated[..., PROXIMAL], saturated[..., PALMS] = first_saturated[..., :5], first_saturated[..., 5:]
        saturated[..., DISTAL] = distal.saturated_open | distal.saturated_closed
        return HandSolution(self.rest_angle_rad + beta, saturated)

    def pressures_for(
        self, angle_rad: np.ndarray, distal_limits_pa: tuple[float, float] = (-np.inf, np.inf)
    ) -> np.ndarray:
        """Closed-form inverse: the 12 pressures that hold 12 joint angles (no external load).

        Per finger the two equilibria are linear in (p_prox, p_dist):
        f_a p_prox + (1 - f_a) p_dist = P_D(b_D) and p_dist V_S' + chi f_a p_prox V_D' = U_S'.
        An angle that no pressure holds gets +inf or -inf (never NaN). Each distal pressure is
        clamped to ``distal_limits_pa`` before the proximal one is solved for it, so a finger
        whose distal target is out of reach still gets the proximal pressure for its angle.
        """
        return self.coupled_inverse(angle_rad, distal_limits_pa, self.independent.slopes, self.distal.slopes)

    def coupled_inverse(
        self,
        angle_rad: np.ndarray,
        distal_limits_pa: tuple[float, float],
        first_slopes: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
        distal_slopes: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    ) -> np.ndarray:
        """``pressures_for`` with the slopes (V', U') of ``independent`` (proximal, then palm
        segments) and of ``distal`` given: exact, or tabulated (slopes.TabulatedInverse)."""
        beta = _twelve_finite(angle_rad, JOINT_NAMES, "angle") - self.rest_angle_rad
        b_prox, b_dist, b_palm = self._split(beta)
        f_a, chi = self.finger.actuation_fraction, self.finger.coupling
        # Proximal and palm segments in one pass over the kinematics (as in ``equilibrium``).
        first = np.concatenate([b_prox, b_palm], axis=-1)
        v_first, u_first = first_slopes(_clip_to(self.independent, first))
        p_first = _beyond_bracket(self.independent, first, u_first / v_first)
        v_d, u_d = v_first[..., :5], u_first[..., :5]
        v_s, u_s = distal_slopes(_clip_to(self.distal, b_dist))
        p_d = u_d / v_d
        p_dist = _beyond_bracket(self.distal, b_dist, (u_s - chi * p_d * v_d) / (v_s - chi * (1 - f_a) * v_d))
        p_d = p_first[..., :5]
        p_dist = np.clip(p_dist, *distal_limits_pa)
        pressure = np.empty(beta.shape)
        pressure[..., DISTAL] = p_dist
        with np.errstate(invalid="ignore"):  # inf - inf where both are out of reach: the proximal one decides
            proximal = (p_d - (1 - f_a) * p_dist) / f_a
        pressure[..., PROXIMAL] = np.where(np.isinf(p_d), p_d, proximal)
        pressure[..., PALMS] = p_first[..., 5:]
        return pressure

    def line_volumes(self, angle_rad: np.ndarray) -> np.ndarray:
        """Gas volume behind each of the 12 valve channels, m^3 (tubing not included)."""
        beta = np.asarray(angle_rad, dtype=np.float64) - self.rest_angle_rad
        b_prox, b_dist, b_palm = self._split(beta)
        f_a = self.finger.actuation_fraction
        v_d = self.proximal.volume(b_prox)
        volume = np.empty(beta.shape)
        volume[..., PROXIMAL] = f_a * v_d
        volume[..., DISTAL] = self.distal.volume(b_dist) + (1 - f_a) * v_d
        volume[..., PALMS] = self.palm.volume(b_palm)
        return volume

    def held_moments_nm(self, pressure_pa: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
        """The moment each actuator exerts on whatever holds its joint at ``angle_rad`` under
        ``pressure_pa`` (12 each; flexing positive, 0 at the free equilibrium): the residual of
        section 7 with M = 0, distal segments with the proximal pressure's leak."""
        beta = np.asarray(angle_rad, dtype=np.float64) - self.rest_angle_rad
        p_prox, p_dist, p_palm = self._split(pressure_pa)
        b_prox, b_dist, b_palm = self._split(beta)
        v_d, u_d = self.proximal.slopes(b_prox)
        moment = np.empty(beta.shape)
        moment[..., PROXIMAL] = self.proximal_pressure(pressure_pa) * v_d - u_d
        leak = self.finger.coupling * self.finger.actuation_fraction * p_prox * v_d
        moment[..., DISTAL] = self.distal.blocked_moment(p_dist, b_dist) + leak
        moment[..., PALMS] = self.palm.blocked_moment(p_palm, b_palm)
        return moment

    def palm_blocked_force_n(self, pressure_pa: np.ndarray) -> np.ndarray:
        """Force of each palm held at rest against a contact at ``palm_contact_lever_m``, (..., 2)."""
        moment = self.palm.blocked_moment(np.asarray(pressure_pa, dtype=np.float64), np.zeros(2))
        return moment / self.palm_contact_lever_m


def _twelve_finite(values: np.ndarray, names: tuple[str, ...], what: str) -> np.ndarray:
    """``values`` (..., 12) as floats; ValueError naming the joints or chambers that are not finite."""
    values = np.asarray(values, dtype=np.float64)
    if values.shape[-1:] != (len(names),):
        raise ValueError(f"expected {len(names)} {what} values (last axis), got shape {values.shape}")
    bad = ~np.isfinite(values)
    if bad.any():
        named = [names[i] for i in np.flatnonzero(bad.reshape(-1, len(names)).any(axis=0))]
        raise ValueError(f"{what} is not finite for {', '.join(named)}")
    return values


def _clip_to(bank: ChamberBank, beta: np.ndarray) -> np.ndarray:
    low, high = bank.bracket
    return np.clip(beta, low, high)


def _beyond_bracket(bank: ChamberBank, beta: np.ndarray, pressure: np.ndarray) -> np.ndarray:
    """``pressure``, but +inf above the bank's bracket and -inf below it: no pressure holds those."""
    low, high = bank.bracket
    return np.where(beta > high, np.inf, np.where(beta < low, -np.inf, pressure))


def fingertip_kinematics(q: np.ndarray, mechanics: FingerMechanics) -> tuple[np.ndarray, np.ndarray]:
    """Planar tip position (2,) and Jacobian (2, 2) of a finger at joint angles q = (q1, q2)."""
    l1, l2 = mechanics.proximal_link_m, mechanics.distal_link_m
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    tip = np.array([l1 * c1 + l2 * c12, -l1 * s1 - l2 * s12])
    jacobian = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [-l1 * c1 - l2 * c12, -l2 * c12]])
    return tip, jacobian
