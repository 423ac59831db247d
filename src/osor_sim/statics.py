"""Statics of a point contact and the small solves it needs, over arrays (pure numpy).

Conventions (``osor_sim.contact``): the force F an object pushes back with at contact point c turns
joint j (hinge o_j, axis a_j) by ``((c - o_j) x F) . a_j = R_j . F`` with ``R_j = a_j x (c - o_j)``,
and the joints' actuators press with moments M: the balance is ``R F = -M``.
"""

from __future__ import annotations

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
