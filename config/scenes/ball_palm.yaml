# One finger holding a ball against the palm: the middle finger's fist curls its pad up under a 40 mm
# ball that touches the palm, and presses it there. The palm pushes back, so the held check
# (docs/scenes.md) finds forces within friction that carry the ball's weight; a single finger on the
# paper's 60 mm ball cannot reach under it (scene ball). The other chambers stay vented and their
# IMUs absent.
description: the middle finger holding a 40 mm ball against the palm (fist, middle finger only)
joints: [middle_proximal, middle_distal]
gesture: fist
sim:
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 40.0, position_mm: [60.0, -3.0, -27.78], mass_kg: 0.05, friction: 0.8}
