# Two fingers: thumb and index pinch a tissue (paper Fig. 10c). The other chambers stay vented, and the
# IMUs only they need are not fitted: the simulated hand never samples them, the driver neither fuses
# nor publishes them, and their joints are reported unknown. The tissue, a 30 mm square a twentieth of
# a millimetre thick, hangs where the thumb and index pads meet in thumb_to_index, square to the line
# between them: pinch_tissue closes both pads on its two faces.
description: two-finger pinch of a tissue between thumb and index; the other fingers and the palm vented
joints: [index_proximal, index_distal, thumb_proximal, thumb_distal]
gesture: pinch_tissue
driver:
  joint_state_rate_hz: 100.0
  imu_rate_hz: 0
sim:
  contact:
    objects:
      - {name: tissue, shape: box, size_mm: [30.0, 30.0, 0.05], position_mm: [67.1, 19.8, -31.1], yaw_pitch_roll_deg: [-1.5, 18.8, 175.4], mass_kg: 0.001, friction: 0.5}
