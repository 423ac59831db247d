"""osor_kinematics: rotations, quaternions and the hand's segment tree, shared by the simulator and the
estimator (which therefore never import each other)."""

from .hand import HandKinematics, load_hand_kinematics

__all__ = ["HandKinematics", "load_hand_kinematics"]
