# The ring finger carrying the paper's 60 mm ball (Sec. V, Fig. 10a). The left palm's rest fold
# tilts the ring finger's flexion plane across the palm, so its tip meets a ball on the palm from
# the side: the hand is turned so that the ball would roll off the palm toward that tip (the palm
# 70 deg from facing up, steeper than its friction cone). `open` straightens the fingers, the ball
# is put against the palm, and the ring finger curls in front of it (`hook_ball_ring`), the others
# straight out of its way; the sequence `carry_ball_ring` does both in one call. The ball rests on
# the fingertip and leans on the palm: carried, by the held check (docs/scenes.md).
description: the hand on its side; the ring finger carries a 60 mm ball against the palm (the sequence carry_ball_ring)
joints: all
gesture: carry_ball_ring
sim:
  mounting_yaw_pitch_roll_deg: [0.0, 56.9, -128.8]
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 60.0, position_mm: [55.0, 5.0, -39.0], mass_kg: 0.1, friction: 0.8, placed_when_clear: true}
