# One finger on a ball (paper Sec. V's 60 mm sphere for each single finger): the ring finger closes
# on a ball placed where its pad meets it, clear of the resting hand; the ball is fixed: pressed,
# not carried (docs/scenes.md). The left palm's rest fold tilts the ring finger's flexion plane
# toward the thumb and its fist pose lies only a little past its rest, so the ball sits just clear
# of the resting finger. The other chambers stay vented and their IMUs absent.
description: the ring finger closing on a 60 mm ball under the palm (fist, ring finger only)
joints: [ring_proximal, ring_distal]
gesture: fist
sim:
  contact:
    objects:
      - {name: ball, shape: sphere, diameter_mm: 60.0, position_mm: [60.0, -14.0, -42.0], mass_kg: 0.1, friction: 0.8}
