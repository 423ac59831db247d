"""Thumb-to-finger postures solved from the kinematics (pure, no rclpy).

An opposition brings the thumb's pad to a fingertip's pad (paper Fig. 9b), or, for a ball grasp, to
a given distance from it: the points of the tips' surfaces that press (``fingertip_pads``), facing
each other, so that the fingers meet skin to skin rather than through each other. The joints that
move are the thumb's two and the right palm's, the finger's two, and for the pinky and ring (which
hang from the left palm) the left palm's; every other joint rests. The solution minimises the
squared pad distance error, and how far the pads are from facing, within each joint's reach (less
a margin, so that a print stiffer than the nominal one still gets there), with a faint pull toward
the middle of each range that picks one natural pose among the many that touch. A seeded random
search in a box that shrinks around its best point, then damped Gauss-Newton steps kept inside the
reach: deterministic, and robust where the reach's bounds are active (plain projected steps stall
there).
"""

from __future__ import annotations

import numpy as np

from osor_actuator import HandModel
from osor_kinematics import HandKinematics
from osor_msgs_py.layout import FINGER_BASE_SEGMENT, FINGERS, joint_index

SAMPLES = 500  # per round of the shrinking random search
ROUNDS = 12
SHRINK = 0.7
ITERATIONS = 20
STEP_RAD = 1e-4  # finite-difference step of the Jacobian
CENTRE_WEIGHT_M2_PER_RAD2 = 1e-6  # (1 mm)^2 per rad^2 from the middle of the range
PRESSURE_WEIGHT_M_PER_PA = 1e-6  # a pressure 1 kPa beyond a limit weighs as 1 mm of pad distance
FACING_WEIGHT_M = 2e-3  # pads' normals a unit from opposite weigh as 2 mm of pad distance
DAMPING = 1e-7  # Levenberg-Marquardt damping of the normal equations (m^2/rad^2)
GRID = 41  # per angle of a finger's (proximal, distal) pair in the table of held angles


def opposition_joints(finger: str) -> list[int]:
    """Indices of the joints an opposition of ``finger`` moves."""
    names = ["thumb_proximal", "thumb_distal", "right_palm", f"{finger}_proximal", f"{finger}_distal"]
    if FINGER_BASE_SEGMENT[finger] == "left_palm":
        names.append("left_palm")
    return [joint_index(name) for name in names]


class HeldAngles:
    """How far beyond the pressure limits each finger's (proximal, distal) angle pair would need to
    go, through the model's coupled inverse (a finger's distal line feeds its proximal segment too,
    so not every pair of angles in the joints' ranges can be held): tabulated once on a grid over
    the given ranges and interpolated, since the inverse itself costs milliseconds per call."""

    def __init__(
        self, model: HandModel, low_rad: np.ndarray, high_rad: np.ndarray, pressure_limits_pa: tuple[float, float]
    ) -> None:
        self.rest_rad = model.rest_angle_rad
        self._proximal = np.array([joint_index(f"{f}_proximal") for f in FINGERS])
        self._distal = np.array([joint_index(f"{f}_distal") for f in FINGERS])
        self._low = np.stack([low_rad[self._proximal], low_rad[self._distal]], -1)  # (5, 2)
        self._step = (np.stack([high_rad[self._proximal], high_rad[self._distal]], -1) - self._low) / (GRID - 1)
        u = np.linspace(0.0, 1.0, GRID)
        grid_p, grid_d = np.meshgrid(u, u, indexing="ij")
        angles = np.tile(self.rest_rad, (GRID * GRID, 1))
        angles[:, self._proximal] = low_rad[self._proximal] + grid_p.reshape(-1, 1) * (GRID - 1) * self._step[:, 0]
        angles[:, self._distal] = low_rad[self._distal] + grid_d.reshape(-1, 1) * (GRID - 1) * self._step[:, 1]
        pressure = model.pressures_for(angles)
        low_pa, high_pa = pressure_limits_pa
        with np.errstate(invalid="ignore"):
            beyond = np.maximum(pressure - high_pa, 0.0) + np.maximum(low_pa - pressure, 0.0)
        beyond = np.nan_to_num(beyond, nan=1e6, posinf=1e6)
        per_finger = beyond[:, self._proximal] + beyond[:, self._distal]  # (G*G, 5)
        self._table = per_finger.T.reshape(len(FINGERS), GRID, GRID)

    def beyond_pa(self, angle_rad: np.ndarray, finger: int) -> np.ndarray:
        """Pressure beyond the limits (Pa, 0 if held) for ``finger``'s angles in ``angle_rad`` (..., 12)."""
        x = np.stack([angle_rad[..., self._proximal[finger]], angle_rad[..., self._distal[finger]]], -1)
        cell = np.clip((x - self._low[finger]) / self._step[finger], 0.0, GRID - 1 - 1e-9)
        i, f = np.floor(cell).astype(np.intp), cell - np.floor(cell)
        t = self._table[finger]
        return (
            t[i[..., 0], i[..., 1]] * (1 - f[..., 0]) * (1 - f[..., 1])
            + t[i[..., 0] + 1, i[..., 1]] * f[..., 0] * (1 - f[..., 1])
            + t[i[..., 0], i[..., 1] + 1] * (1 - f[..., 0]) * f[..., 1]
            + t[i[..., 0] + 1, i[..., 1] + 1] * f[..., 0] * f[..., 1]
        )


def solve_opposition(
    kinematics: HandKinematics,
    held: HeldAngles,
    finger: str,
    *,
    low_rad: np.ndarray,
    high_rad: np.ndarray,
    gap_m: float = 0.0,
) -> tuple[np.ndarray, float]:
    """Joint angles (12,) that put the thumb's pad ``gap_m`` from ``finger``'s pad, and the distance
    error (m) they leave; joints not involved rest. Both fingers' angles must be ``held`` by
    pressures within the limits."""
    if finger not in FINGERS or finger == "thumb":
        raise ValueError(f"a thumb opposition needs another finger: one of {', '.join(FINGERS[:-1])}")
    moved = np.array(opposition_joints(finger))
    low, high = low_rad[moved], high_rad[moved]
    thumb, other = FINGERS.index("thumb"), FINGERS.index(finger)
    centre = 0.5 * (low + high)
    rest_rad = held.rest_rad

    def residuals(x: np.ndarray) -> np.ndarray:
        """(..., k + n): the pad error (the pads' difference when they are to touch, smooth where
        the distance is not; else the distance error), then how far they are from facing, the
        pressures beyond the limits and the pull toward the range's middle."""
        q = np.broadcast_to(rest_rad, (*x.shape[:-1], rest_rad.size)).copy()
        q[..., moved] = x
        pads, normals = kinematics.fingertip_pads(q)
        apart = pads[..., thumb, :] - pads[..., other, :]
        error = apart if gap_m == 0.0 else (np.linalg.norm(apart, axis=-1) - gap_m)[..., None]
        facing = FACING_WEIGHT_M * (normals[..., thumb, :] + normals[..., other, :])
        beyond = np.stack([held.beyond_pa(q, thumb), held.beyond_pa(q, other)], -1)
        return np.concatenate(
            [error, facing, PRESSURE_WEIGHT_M_PER_PA * beyond, np.sqrt(CENTRE_WEIGHT_M2_PER_RAD2) * (x - centre)], -1
        )

    def pad_error_m(x: np.ndarray) -> float:
        return float(np.linalg.norm(residuals(x)[: 3 if gap_m == 0.0 else 1]))

    rng = np.random.default_rng(0)
    best = centre
    span = high - low
    for _ in range(ROUNDS):  # a box that shrinks around the best point found so far
        samples = np.clip(best + (rng.random((SAMPLES, moved.size)) - 0.5) * span, low, high)
        samples[0] = best
        best = samples[np.argmin(np.sum(residuals(samples) ** 2, axis=-1))]
        span = span * SHRINK
    x = best[None, :]
    eye = np.eye(moved.size) * STEP_RAD
    for _ in range(ITERATIONS):  # then damped Gauss-Newton, kept inside the box
        r = residuals(x)
        jac = (residuals(x[:, None, :] + eye) - r[:, None, :]) / STEP_RAD
        jt_j = jac @ np.swapaxes(jac, 1, 2) + DAMPING * np.eye(moved.size)
        trial = np.clip(x + np.linalg.solve(jt_j, -(jac @ r[:, :, None]))[..., 0], low, high)
        if np.sum(residuals(trial) ** 2) >= np.sum(r**2):
            break
        x = trial
    best = x[0]
    angles = rest_rad.copy()
    angles[moved] = best
    return angles, pad_error_m(best)
