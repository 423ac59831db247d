"""How close the driver's joint angles come to the simulated hand's true ones, shared by the tests.

The simulated IMUs carry 2 mg of accelerometer bias (sim.yaml), which a 6-axis IMU cannot tell
from tilt: it shifts a joint's gravity angle by up to about 1 deg (0.3 deg RMS over the joints);
the rest is the estimator's noise and the few milliseconds between a sample and the plant's state.
"""

import numpy as np

LIVE_ANGLE_TOLERANCE_RAD = np.deg2rad(2.0)
