# The pinky carrying the paper's 60 mm ball (Sec. V, Fig. 10a), as `hook_ball_ring` for the ring
# finger: the hand turned so that the ball would roll off the palm toward the pinky's tip (the palm
# 70 deg from facing up), `open`, the ball put against the palm, the pinky curled in front of it
# (`hook_ball_pinky`); the sequence `carry_ball_pinky` does both. Carried, by the held check.
description: the hand on its side; the pinky carries a 60 mm ball against the palm (the sequence carry_ball_pinky)
joints: all
gesture: carry_ball_pinky
sim:
  mounting_yaw_pitch_roll_deg: [0.0, 66.6, -146.5]
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 60.0, position_mm: [50.0, -5.0, -38.0], mass_kg: 0.1, friction: 0.8, placed_when_clear: true}
