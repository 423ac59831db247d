# One finger on a ball (paper Sec. V's 60 mm sphere for each single finger). The simulated ball sits
# under the palm where the middle finger closes on it; the finger stops on its surface and presses
# with what its pressure gives. The ball is fixed: pressed, not carried (docs/scenes.md). The other
# chambers stay vented and their IMUs absent.
description: the middle finger closing on a 60 mm ball under the palm (fist, middle finger only)
joints: [middle_proximal, middle_distal]
gesture: fist
sim:
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 60.0, position_mm: [40.0, -5.0, -50.0], mass_kg: 0.1, friction: 0.8}
