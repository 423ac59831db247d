"""Motion of the palm base (the wrist): a seeded, smooth, quasi-periodic rotation and translation,
relative to the palm base's configured pose (``kinematics.yaml``).

Roll, pitch and yaw (intrinsic z-y'-x'') and the position are each a sum of sinusoids with
incommensurate frequencies and seeded phases, so over a minute the hand visits many orientations,
including some where finger hinges (roll near +-90 deg) or palm hinges (pitch near +-90 deg) turn
vertical and gravity no longer shows their angle. Everything is analytic in time: orientation,
body angular velocity and linear acceleration at any array of times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_kinematics.rotations import from_yaw_pitch_roll

#: Frequencies (Hz) of the components of yaw, pitch and roll, and of the position; chosen
#: mutually incommensurate so the motion never repeats within a run.
_ANGLE_FREQUENCIES_HZ = np.array([[0.031, 0.083, 0.67], [0.047, 0.109, 0.53], [0.059, 0.127, 0.71]])
_POSITION_FREQUENCIES_HZ = np.array([0.23, 0.37, 0.61])


@dataclass(frozen=True)
class WristMotionSettings:
    enabled: bool = False
    yaw_amplitude_rad: float = np.deg2rad(60.0)
    pitch_amplitude_rad: float = np.deg2rad(70.0)
    roll_amplitude_rad: float = np.deg2rad(95.0)
    translation_amplitude_m: float = 0.05


class WristMotion:
    """Palm-base pose over time; ``amplitudes`` split 55/35/10 % over three components per angle."""

    def __init__(self, settings: WristMotionSettings, rng: np.random.Generator) -> None:
        self.settings = settings
        total = np.array([settings.yaw_amplitude_rad, settings.pitch_amplitude_rad, settings.roll_amplitude_rad])
        self._amplitude = total[:, None] * np.array([0.55, 0.35, 0.10]) * float(settings.enabled)
        self._omega = 2.0 * np.pi * _ANGLE_FREQUENCIES_HZ
        self._phase = rng.uniform(0.0, 2.0 * np.pi, _ANGLE_FREQUENCIES_HZ.shape)
        self._position_amplitude = settings.translation_amplitude_m * float(settings.enabled)
        self._position_omega = 2.0 * np.pi * _POSITION_FREQUENCIES_HZ
        self._position_phase = rng.uniform(0.0, 2.0 * np.pi, 3)

    def _angles(self, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        arg = self._omega * time_s[..., None, None] + self._phase
        angles = (self._amplitude * np.sin(arg)).sum(-1)
        rates = (self._amplitude * self._omega * np.cos(arg)).sum(-1)
        return angles, rates  # (..., 3) yaw, pitch, roll and their derivatives

    def orientation(self, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-from-palm-base rotations (..., 3, 3) and body angular velocities (..., 3)."""
        if not self.settings.enabled:
            shape = np.shape(time_s)
            return np.broadcast_to(np.eye(3), (*shape, 3, 3)), np.zeros((*shape, 3))
        (yaw, pitch, roll), (dyaw, dpitch, droll) = (np.moveaxis(a, -1, 0) for a in self._angles(time_s))
        rotation = from_yaw_pitch_roll(np.stack([yaw, pitch, roll], axis=-1))
        # Body rates of intrinsic z-y'-x'' angles.
        body = np.stack(
            [
                droll - dyaw * np.sin(pitch),
                dpitch * np.cos(roll) + dyaw * np.cos(pitch) * np.sin(roll),
                -dpitch * np.sin(roll) + dyaw * np.cos(pitch) * np.cos(roll),
            ],
            axis=-1,
        )
        return rotation, body

    def acceleration_m_s2(self, time_s: np.ndarray) -> np.ndarray:
        """World linear acceleration of the palm base origin, (..., 3)."""
        if not self.settings.enabled:
            return np.zeros((*np.shape(time_s), 3))
        arg = self._position_omega * time_s[..., None] + self._position_phase
        return -self._position_amplitude * self._position_omega**2 * np.sin(arg)
