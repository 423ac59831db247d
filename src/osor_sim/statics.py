"""Statics of point contacts and the small solves they need, over arrays (pure numpy).

Conventions (``osor_sim.contact``): the force F an object pushes back with at contact point c turns
joint j (hinge o_j, axis a_j) by ``((c - o_j) x F) . a_j = R_j . F`` with ``R_j = a_j x (c - o_j)``,
and the joints' actuators press with moments M: the balance is ``R F = -M``. Forces on an object
(``unbalanced_load``) are what the hand exerts on it, the normal n pointing from the hand into it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def contact_normal_force(turn: np.ndarray, balance_nm: np.ndarray, normal: np.ndarray, friction: float) -> float:
    """The normal force (N) of one contact whose force F must satisfy ``turn @ F = balance_nm``
    (one row per joint it holds back): the least such force, which an isotropically compliant
    contact takes (one joint: F along the way its rotation would move the point), its tangential
    part cut to the friction cone's edge where it would leave the cone; 0 if it would pull."""
    force = np.linalg.lstsq(turn, balance_nm, rcond=None)[0]
    normal_n = float(force @ normal)
    if normal_n <= 0.0:
        return 0.0
    tangential = force - normal_n * normal
    size = float(np.linalg.norm(tangential))
    if size <= friction * normal_n:
        return normal_n
    along_edge = turn @ (normal + friction * tangential / size)
    return max(float(along_edge @ balance_nm) / max(float(along_edge @ along_edge), 1e-300), 0.0)


#: Iterations of the accelerated projected gradient in ``unbalanced_load`` before it gives its best.
BALANCE_ITERATIONS = 5000
#: ``unbalanced_load`` gives up on a residual that has fallen by less than this share over the last
#: ``BALANCE_STALL[1]`` iterations while above twice the tolerance.
BALANCE_STALL = (1e-3, 100)


@dataclass(frozen=True)
class ObjectContacts:
    """The contacts on one object, each a soft pad: contact i at ``point_m[i]`` (relative to where
    the load acts, m) pushes into the object along ``normal[i]`` (unit, from the hand into the
    object) with a normal force N between 0 and ``normal_n[i]``, what its actuator presses with
    now (a finger pushes less as the object gives way from it), or with any N >= 0 where it is a
    rigid part of the hand that reacts (``reacting[i]``, ``normal_n`` unused). Friction bounds its
    tangential force T and its moment M about the normal together (the soft-finger contact's
    elliptic cone): ``sqrt(|T|^2 + (M / torsion_m[i])^2) <= friction[i] N``, ``torsion_m`` the
    lever of its contact patch. Without that moment, two point contacts could never resist a turn
    about the line through them.

    Each contact's load is its force and its moment over ``torsion_m``, (C, 4): both in N."""

    point_m: np.ndarray  # (C, 3)
    normal: np.ndarray  # (C, 3)
    normal_n: np.ndarray  # (C,)
    friction: np.ndarray  # (C,)
    reacting: np.ndarray  # (C,) bool
    torsion_m: np.ndarray  # (C,)

    def _split(self, load: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A (C, 4) load's normal part, tangential part (C, 4: force across and moment) and its size."""
        along = (load[:, :3] * self.normal).sum(axis=-1)
        across = load.copy()
        across[:, :3] -= along[:, None] * self.normal
        return along, across, np.sqrt((across * across).sum(axis=-1))

    def project(self, load: np.ndarray) -> np.ndarray:
        """The nearest loads (C, 4) the contacts can exert: onto each friction cone (kept inside,
        onto the edge, or to 0), and where that pushes harder than an actuated contact's
        ``normal_n``, onto the cone's cap there (the tangential part cut to the cap's edge)."""
        mu = self.friction
        along, across, size = self._split(load)
        inside = size <= mu * along
        edge = np.maximum((along + mu * size) / (1.0 + mu * mu), 0.0)
        new_along = np.where(inside, along, edge)
        new_size = np.where(inside, size, mu * edge)
        capped = ~self.reacting & (new_along > self.normal_n)
        new_along = np.where(capped, self.normal_n, new_along)
        new_size = np.where(capped, np.minimum(size, mu * self.normal_n), new_size)
        projected = (new_size / np.maximum(size, 1e-300))[:, None] * across
        projected[:, :3] += new_along[:, None] * self.normal
        return projected

    def least_share(self, share: np.ndarray) -> float:
        """The least of ``sum_i share[i] . load_i`` over the loads the contacts can exert (``share``
        (C, 4)); -inf where a reacting contact can make it as negative as it likes."""
        along, _, across = self._split(share)
        if (self.reacting & (along < self.friction * across)).any():
            return -np.inf
        slope = along - self.friction * across  # per unit of normal force, along the cone's edge
        return float(np.where(self.reacting, 0.0, self.normal_n * np.minimum(slope, 0.0)).sum())


def unbalanced_load(
    contacts: ObjectContacts, load_n: np.ndarray, tolerance_n: float, *, torque: bool = True
) -> tuple[float, float]:
    """Bounds (low, high; N) on the smallest wrench ``contacts`` leave on an object under ``load_n``
    (its weight, acting where the contacts' points are measured from) when friction does its best:
    whether the contacts can hold it is whether that is 0.

    The wrench is the force and the torque (over the contacts' largest lever, so both are in N)
    that no choice of their loads cancels; without ``torque``, the force alone (a limp object,
    which turns until its load hangs below its contacts). Accelerated projected gradient on the
    loads, stopped once ``high <= tolerance_n`` (held), once ``low > tolerance_n`` (not held,
    certified by the dual bound along the residual), once ``high`` has stalled above it
    (``BALANCE_STALL``: a reacting contact's unbounded force can leave no dual bound), or after
    ``BALANCE_ITERATIONS``."""
    load = np.concatenate([load_n, np.zeros(3)])
    contacts = _merged(contacts)
    count = len(contacts.point_m)
    if not count:
        size = float(np.linalg.norm(load))
        return size, size
    point = contacts.point_m
    scale_m = max(float(np.sqrt((point * point).sum(axis=-1)).max()), 1e-6)
    lever = point / scale_m
    # The torque (over scale_m) of one newton of a contact's fourth load, its moment over torsion_m.
    spin = (contacts.torsion_m / scale_m)[:, None] * contacts.normal
    if not torque:  # no torque to balance: no load turns the object
        lever, spin = np.zeros_like(lever), np.zeros_like(spin)
    # 1 / a bound on |A|^2, A: the contacts' loads -> the wrench on the object.
    step = 1.0 / (count + float((lever * lever).sum() + (spin * spin).sum()))

    def residual(loads: np.ndarray) -> np.ndarray:
        torque = cross(lever, loads[:, :3]).sum(axis=0) + (loads[:, 3:] * spin).sum(axis=0)
        return load + np.concatenate([loads[:, :3].sum(axis=0), torque])

    def share(wrench: np.ndarray) -> np.ndarray:
        """A^T w: each contact's load's share of w . (A loads), (w_F + w_tau x lever, spin . w_tau)."""
        return np.concatenate([wrench[:3] + cross(wrench[3:], lever), (spin @ wrench[3:])[:, None]], axis=-1)

    loads = contacts.project(np.zeros((count, 4)))
    previous, momentum, t = loads, loads, 1.0
    low, high = 0.0, float(np.linalg.norm(residual(loads)))
    stall_share, stall_iterations = BALANCE_STALL
    checkpoint = high
    for iteration in range(1, BALANCE_ITERATIONS + 1):
        loads = contacts.project(momentum - step * share(residual(momentum)))
        r = residual(loads)
        high = min(high, float(np.sqrt(r @ r)))
        if high <= tolerance_n:
            break
        # |x| >= u . x for the unit u along the residual: its least over every contact's loads.
        u = r / np.sqrt(r @ r)
        low = max(low, float(u @ load) + contacts.least_share(share(u)))
        if low > tolerance_n:
            break
        if iteration % stall_iterations == 0:
            if high > 2.0 * tolerance_n and checkpoint - high < stall_share * high:
                break
            checkpoint = high
        if float((loads - previous).ravel() @ (momentum - loads).ravel()) > 0.0:
            t = 1.0  # restart when the momentum points uphill
        t_next = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        momentum = loads + ((t - 1.0) / t_next) * (loads - previous)
        previous, t = loads, t_next
    return low, high


#: Contacts whose points and normals agree to this (m, and as unit vectors) are one contact.
_SAME_CONTACT = 1e-9


def _merged(contacts: ObjectContacts) -> ObjectContacts:
    """One contact for each set at one point along one normal, of one friction, lever and kind:
    their cones add up to that cone with the sum of their caps. Duplicates (palm lines that meet
    the object where they meet each other) otherwise only slow the balance down, which can then
    stop at a loose upper bound: the unbalanced load it reports."""
    key = np.column_stack(
        [
            np.round(contacts.point_m / _SAME_CONTACT),
            np.round(contacts.normal / _SAME_CONTACT),
            contacts.friction,
            contacts.torsion_m,
            contacts.reacting,
        ]
    )
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    if len(first) == len(key):
        return contacts
    return ObjectContacts(
        contacts.point_m[first], contacts.normal[first], np.bincount(inverse.ravel(), weights=contacts.normal_n),
        contacts.friction[first], contacts.reacting[first], contacts.torsion_m[first],
    )  # fmt: skip


def solve_2x2(
    matrix: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], vector: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """The 2x2 systems ``[[a, b], [c, d]] (x, y) = (u, v)``, given as their entries (arrays of one
    shape), by Cramer's rule in one pass; NaN where a matrix is singular (no unique solution)."""
    (a, b, c, d), (u, v) = matrix, vector
    determinant = a * d - b * c
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), np.maximum(np.abs(c), np.abs(d))) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = np.where(np.abs(determinant) > 1e-12 * scale, 1.0 / determinant, np.nan)
    return (d * u - b * v) * inverse, (a * v - c * u) * inverse


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis (3,), without ``np.cross``'s per-call overhead."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)
