# Thumb and index pinch a tissue (paper Fig. 10c): the hand opens, a 1 g, 0.1 mm sheet is put where
# the pads meet, and the pinch closes on it (the sequence `pick_tissue`). The sheet is limp, so it is
# held where the pads squeeze it from both sides within friction; neither pad alone holds it. The
# other chambers stay vented and the IMUs only they need are not fitted, as in `pinch`.
description: thumb and index pinch a tissue put between them (the sequence pick_tissue)
joints: [index_proximal, index_distal, thumb_proximal, thumb_distal]
gesture: pick_tissue
driver:
  joint_state_rate_hz: 100.0
  imu_rate_hz: 0
sim:
  contact:
    objects:
      - {name: tissue, shape: sheet, size_mm: [40.0, 40.0], thickness_mm: 0.1, position_mm: [73.5, 20.1, -40.9], yaw_pitch_roll_deg: [-3.2, 12.5, -28.3], mass_kg: 0.001, friction: 0.8, placed_when_clear: true}
