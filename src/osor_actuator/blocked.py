"""Blocked fingertip force: the finger pressed at its rest pose against a frictionless force sensor.

Protocol (aob_model.md section 8): the sensor normal n is the direction in which the free tip
starts to move, ``v = J(q0) C [V_D'(0), V_S'(0) + chi f_a V_D'(0)]`` with ``C = diag(1/K0_D,
1/K0_S)``. Unknowns (b_D, b_S, N): the joint torques balance the contact force,
``tau(b) - N J(q)^T n = 0``, and the tip stays on the sensor plane, ``n . (x(q) - x(q0)) = 0``.
Solved by Newton with a finite-difference Jacobian from the linearised force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .hand import HandModel, fingertip_kinematics

NEWTON_STEPS = 30
_FD = 1e-7


@dataclass(frozen=True)
class BlockedForce:
    force_n: float  # normal force the fingertip exerts on the sensor
    beta_rad: tuple[float, float]  # joint shifts (proximal, distal) while blocked
    normal: tuple[float, float]  # sensor normal in the finger's plane


def _torques(model: HandModel, digit: int, p_prox: float, p_dist: float, beta: np.ndarray) -> np.ndarray:
    """Joint torques tau = (r_D, r_S) at M = 0 for finger ``digit``, N m."""
    f_a, chi = model.finger.actuation_fraction, model.finger.coupling
    b_d = np.zeros(5)
    b_s = np.zeros(5)
    b_d[digit], b_s[digit] = beta
    v_d, u_d = model.proximal.slopes(b_d)
    v_s, u_s = model.distal.slopes(b_s)
    p_d = f_a * p_prox + (1 - f_a) * p_dist
    return np.array([p_d * v_d[digit] - u_d[digit], p_dist * v_s[digit] - u_s[digit] + chi * f_a * p_prox * v_d[digit]])


def finger_blocked_force(
    model: HandModel, digit: int, p_prox: float, p_dist: float, rest_rad: tuple[float, float]
) -> BlockedForce:
    """Blocked force of finger ``digit`` (index into FINGERS) at the given chamber pressures."""
    mechanics = model.finger
    q0 = np.asarray(rest_rad, dtype=np.float64)
    tip0, jacobian0 = fingertip_kinematics(q0, mechanics)
    zero = np.zeros(5)
    v_d0 = model.proximal.volume_slope(zero)[digit]
    v_s0 = model.distal.volume_slope(zero)[digit]
    compliance = np.diag([1 / model.proximal.rest_stiffness[digit], 1 / model.distal.rest_stiffness[digit]])
    motion = jacobian0 @ compliance @ np.array([v_d0, v_s0 + mechanics.coupling * mechanics.actuation_fraction * v_d0])
    normal = motion / np.linalg.norm(motion)

    def residual(x: np.ndarray) -> np.ndarray:
        beta, force = x[:2], x[2]
        tip, jacobian = fingertip_kinematics(q0 + beta, mechanics)
        return np.concatenate(
            [_torques(model, digit, p_prox, p_dist, beta) - force * jacobian.T @ normal, [normal @ (tip - tip0)]]
        )

    # Linearised start: N = n.J C tau0 / (n.J C J^T n).
    tau0 = _torques(model, digit, p_prox, p_dist, np.zeros(2))
    force0 = normal @ jacobian0 @ compliance @ tau0 / (normal @ jacobian0 @ compliance @ jacobian0.T @ normal)
    x = np.array([0.0, 0.0, force0])
    for _ in range(NEWTON_STEPS):
        r = residual(x)
        jac = np.column_stack([(residual(x + _FD * e) - residual(x - _FD * e)) / (2 * _FD) for e in np.eye(3)])
        step = np.linalg.solve(jac, r)
        x = x - step
        if np.max(np.abs(step)) < 1e-13:
            break
    return BlockedForce(float(x[2]), (float(x[0]), float(x[1])), (float(normal[0]), float(normal[1])))
