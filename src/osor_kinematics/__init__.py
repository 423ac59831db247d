"""osor_kinematics: rotations and the hand's segment tree, shared by the simulator and the estimator."""

from .hand import HandKinematics, load_hand_kinematics

__all__ = ["HandKinematics", "load_hand_kinematics"]
