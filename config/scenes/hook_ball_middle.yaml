# One finger carrying the paper's 60 mm ball (Sec. V, Fig. 10a). The hand hangs fingers down, tilted
# 15 deg from vertical (hanging straight, the palm hinges would be vertical, and no IMU could see
# their angles); `open` straightens the fingers, and the ball is put against the palm where the
# resting thumb lay; then the middle finger curls under it (`hook_ball_middle`), the others held
# straight out of its way; the sequence `carry_ball_middle` does both in one call. The ball rests
# on the fingertip and leans on the palm: carried, by the held check (docs/scenes.md).
description: the hand hanging fingers down; the middle finger carries a 60 mm ball against the palm (the sequence carry_ball_middle)
joints: all
gesture: carry_ball_middle
sim:
  mounting_yaw_pitch_roll_deg: [0.0, 75.0, 0.0]
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 60.0, position_mm: [50.0, 5.0, -38.95], mass_kg: 0.1, friction: 0.8, placed_when_clear: true}
