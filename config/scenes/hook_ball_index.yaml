# The same for the index finger (Sec. V, Fig. 10a): the hand hangs fingers down (tilted 15 deg), opens,
# the 60 mm ball is put against the palm, and the index finger curls under it (`hook_ball_index`):
# carried. The sequence `carry_ball_index` does both in one call.
description: the hand hanging fingers down; the index finger carries a 60 mm ball against the palm (the sequence carry_ball_index)
joints: all
gesture: carry_ball_index
sim:
  mounting_yaw_pitch_roll_deg: [0.0, 75.0, 0.0]
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 60.0, position_mm: [45.0, 18.0, -38.2], mass_kg: 0.1, friction: 0.8, placed_when_clear: true}
