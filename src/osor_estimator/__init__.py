"""osor_estimator: joint angles and rates from the hand's 13 IMUs (pure numpy, no rclpy).

``angles``: angle utilities (quaternions and rotations live in ``osor_kinematics``); ``frames``:
how each joint sees its two IMUs; ``hinge_filter``: the vectorised estimator; ``quaternion_imus``:
IMUs that fuse on board; ``offline``: the filter over a recorded series;
``calibration``: hinge axes and zero offsets from a short motion.
"""

from .frames import JointFrames
from .hinge_filter import EstimatorSettings, HingeFilter

__all__ = ["EstimatorSettings", "HingeFilter", "JointFrames"]
