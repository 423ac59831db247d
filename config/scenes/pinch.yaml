# Two fingers: thumb and index close the tissue pinch of paper Fig. 10c, with nothing between them
# (the scene `tissue` puts a tissue there). The other chambers stay vented, and the IMUs only they
# need are not fitted: the simulated hand never samples them, the driver neither fuses nor publishes
# them, and their joints are reported unknown.
description: thumb and index close a two-finger pinch (no object); the other fingers and the palm vented
joints: [index_proximal, index_distal, thumb_proximal, thumb_distal]
gesture: pinch_tissue
driver:
  joint_state_rate_hz: 100.0
  imu_rate_hz: 0
