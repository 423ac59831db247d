# One finger on a ball (paper Sec. V's 60 mm sphere for each single finger): the thumb closes on a
# ball placed where its pad meets it, clear of the resting hand. The ball is fixed: pressed, not
# carried (docs/scenes.md). The other chambers stay vented and their IMUs absent.
description: the thumb closing on a 60 mm ball under the palm (fist, thumb only)
joints: [thumb_proximal, thumb_distal]
gesture: fist
sim:
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 60.0, position_mm: [35.0, -20.0, -50.0], mass_kg: 0.1, friction: 0.8}
