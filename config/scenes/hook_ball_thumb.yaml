# The thumb carrying the paper's 60 mm ball (Sec. V, Fig. 10a), as `hook_ball_ring` for the ring
# finger: the thumb folds across the palm toward its heel, so the ball lies at the heel of the palm
# and the hand is turned so that it would roll off toward the thumb's tip (the palm 70 deg from
# facing up); `open`, the ball put there, the thumb folded in front of it (`hook_ball_thumb`); the
# sequence `carry_ball_thumb` does both. Carried, by the held check.
description: the hand on its side; the thumb carries a 60 mm ball against the palm (the sequence carry_ball_thumb)
joints: all
gesture: carry_ball_thumb
sim:
  mounting_yaw_pitch_roll_deg: [0.0, 76.4, -166.2]
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 60.0, position_mm: [-5.0, 5.0, -38.4], mass_kg: 0.1, friction: 0.8, placed_when_clear: true}
