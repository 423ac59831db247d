# Gestures of the OSOR hand as joint-angle targets (src/osor_gestures, docs/gestures.md).
#
# Angles are degrees of flexion from straight (0 = flat, positive toward the palm). The vented
# hand rests at its printed pre-bend (about 45 deg per finger joint, config/actuators.yaml), and
# a joint a gesture does not mention rests too. Each gesture becomes the Trigger service
# /osor/gestures/<name>; the AOB model's coupled inverse turns it into 12 pressures.
#
# Reach of the nominal hand over -50..140 kPa (proximal, distal joint):
#   pinky, ring 27..93, 20..105; middle, index 18..93, 7..105; thumb 1..93, -16..105;
#   left palm 40..68; right palm -20..21. A target beyond its joint's reach is an error.
# Each gesture has a kind (basic, number, opposition, grasp, pinch, palm). "opposition" solves the
# thumb, right palm, the finger and (pinky, ring) left palm from the kinematics so that the thumb's
# pad meets the fingertip's pad, facing it, or stays gap_mm from it (a ball of that diameter between).
# The hand has no abduction joints (fingers cannot spread or close sideways): grasps of the
# manufacturing taxonomy that spread the fingers around an object are approximated by curling them.
# A finger's distal line also inflates its proximal segment's ventilation chamber, so a fully
# curled distal joint pulls the proximal joint to at least ~70 deg: no posture can be "hooked"
# with a straight proximal joint.

postures:            # per-finger shapes: proximal and distal joint angle, deg
  extended: {proximal: 32.0, distal: 25.0}      # vacuum straightens the finger (a margin inside every digit's reach)
  curled: {proximal: 80.0, distal: 92.0}        # closed into the palm, a margin inside every print's reach
  hooked: {proximal: 72.0, distal: 98.0}        # distal joint closed (a margin inside its reach), proximal as open as it can be
  pinch: {proximal: 62.0, distal: 70.0}         # fingertip toward the thumb tip
  thumb_across: {proximal: 80.0, distal: 85.0}  # thumb folded over the palm
  cupped: {proximal: 45.0, distal: 50.0}        # gently curved, as around a ball
  wrap_large: {proximal: 50.0, distal: 40.0}    # around a cylinder of about 100 mm
  wrap_medium: {proximal: 62.0, distal: 58.0}   # around a cylinder of about 50 mm
  wrap_small: {proximal: 75.0, distal: 80.0}    # around a bar of about 25 mm
  press: {proximal: 55.0, distal: 35.0}         # thumb pad pressed on an object's side

gestures:
  relax:
    kind: basic
    description: every chamber vented; the hand rests at its printed pre-bend
  open:
    kind: basic
    description: all fingers straightened by vacuum, palm flat
    fingers: {pinky: extended, ring: extended, middle: extended, index: extended, thumb: extended}
    joints: {left_palm: 40.0, right_palm: -14.0}
  fist:
    kind: basic
    description: all fingers closed, thumb over them, palm cupped
    fingers: {pinky: curled, ring: curled, middle: curled, index: curled, thumb: thumb_across}
    joints: {left_palm: 60.0, right_palm: 15.0}

  # Chinese number gestures 0-9 (paper Fig. 9c).
  number_0:
    kind: number
    description: "零: closed fist"
    fingers: {pinky: curled, ring: curled, middle: curled, index: curled, thumb: thumb_across}
    joints: {left_palm: 60.0, right_palm: 15.0}
  number_1:
    kind: number
    description: "一: index finger up"
    fingers: {pinky: curled, ring: curled, middle: curled, index: extended, thumb: thumb_across}
    joints: {left_palm: 55.0, right_palm: 15.0}
  number_2:
    kind: number
    description: "二: index and middle fingers up"
    fingers: {pinky: curled, ring: curled, middle: extended, index: extended, thumb: thumb_across}
    joints: {left_palm: 55.0, right_palm: 15.0}
  number_3:
    kind: number
    description: "三: index, middle and ring fingers up, thumb holds the pinky"
    fingers: {pinky: curled, ring: extended, middle: extended, index: extended, thumb: thumb_across}
    joints: {left_palm: 50.0, right_palm: 15.0}
  number_4:
    kind: number
    description: "四: four fingers up, thumb folded across the palm"
    fingers: {pinky: extended, ring: extended, middle: extended, index: extended, thumb: thumb_across}
    joints: {left_palm: 40.0, right_palm: 15.0}
  number_5:
    kind: number
    description: "五: open hand"
    fingers: {pinky: extended, ring: extended, middle: extended, index: extended, thumb: extended}
    joints: {left_palm: 40.0, right_palm: -14.0}
  number_6:
    kind: number
    description: "六: thumb and pinky out, the rest closed"
    fingers: {pinky: extended, ring: curled, middle: curled, index: curled, thumb: extended}
    joints: {left_palm: 40.0, right_palm: -14.0}
  number_7:
    kind: number
    description: "七: thumb, index and middle fingertips pinched together"
    fingers: {pinky: curled, ring: curled, middle: pinch, index: pinch, thumb: pinch}
    joints: {left_palm: 55.0, right_palm: 15.0}
  number_8:
    kind: number
    description: "八: thumb and index finger out (an L)"
    fingers: {pinky: curled, ring: curled, middle: curled, index: extended, thumb: extended}
    joints: {left_palm: 55.0, right_palm: -14.0}
  number_9:
    kind: number
    description: "九: index finger hooked, the rest closed"
    fingers: {pinky: curled, ring: curled, middle: curled, index: hooked, thumb: thumb_across}
    joints: {left_palm: 55.0, right_palm: 15.0}

  # Thumb-to-fingertip oppositions (paper Fig. 9b), solved from the kinematics.
  thumb_to_index:
    kind: opposition
    description: thumb tip touches the index fingertip
    opposition: {finger: index}
  thumb_to_middle:
    kind: opposition
    description: thumb tip touches the middle fingertip
    opposition: {finger: middle}
  thumb_to_ring:
    kind: opposition
    description: thumb tip touches the ring fingertip (the left palm folds toward the thumb)
    opposition: {finger: ring}
  thumb_to_pinky:
    kind: opposition
    description: thumb tip touches the pinky fingertip (the left palm folds toward the thumb)
    opposition: {finger: pinky}

  # Cutkosky's manufacturing grasp taxonomy (paper Fig. 10b), numbered as in the taxonomy.
  large_diameter:
    kind: grasp
    description: "1, heavy wrap, large diameter: every finger and the thumb around a large cylinder"
    fingers: {pinky: wrap_large, ring: wrap_large, middle: wrap_large, index: wrap_large, thumb: wrap_large}
    joints: {left_palm: 50.0, right_palm: 10.0}
  small_diameter:
    kind: grasp
    description: "2, heavy wrap, small diameter: fingers closed around a thin bar, thumb over them"
    fingers: {pinky: wrap_small, ring: wrap_small, middle: wrap_small, index: wrap_small, thumb: wrap_small}
    joints: {left_palm: 55.0, right_palm: 12.0}
  medium_wrap:
    kind: grasp
    description: "3, medium wrap: fingers and thumb around a medium cylinder"
    fingers: {pinky: wrap_medium, ring: wrap_medium, middle: wrap_medium, index: wrap_medium, thumb: wrap_medium}
    joints: {left_palm: 50.0, right_palm: 8.0}
  adducted_thumb:
    kind: grasp
    description: "4, adducted thumb: fingers wrap a handle, the thumb lies straight along it"
    fingers: {pinky: wrap_small, ring: wrap_small, middle: wrap_small, index: wrap_small, thumb: extended}
    joints: {left_palm: 50.0, right_palm: -10.0}
  light_tool:
    kind: grasp
    description: "5, light tool: fingers wrap a tool handle, the thumb presses it from the side"
    fingers: {pinky: wrap_small, ring: wrap_small, middle: wrap_small, index: wrap_small, thumb: press}
    joints: {left_palm: 50.0, right_palm: 10.0}
  thumb_4_finger:
    kind: grasp
    description: "6, thumb-4 finger: four fingertips and the thumb tip on a prismatic object"
    fingers: {pinky: pinch, ring: pinch, middle: pinch, index: pinch, thumb: pinch}
    joints: {left_palm: 55.0, right_palm: 12.0}
  thumb_3_finger:
    kind: grasp
    description: "7, thumb-3 finger: index, middle and ring fingertips and the thumb tip"
    fingers: {pinky: curled, ring: pinch, middle: pinch, index: pinch, thumb: pinch}
    joints: {left_palm: 55.0, right_palm: 12.0}
  thumb_2_finger:
    kind: grasp
    description: "8, thumb-2 finger: index and middle fingertips and the thumb tip"
    fingers: {pinky: curled, ring: curled, middle: pinch, index: pinch, thumb: pinch}
    joints: {left_palm: 55.0, right_palm: 12.0}
  thumb_index:
    kind: grasp
    description: "9, thumb-index finger: a small object between thumb tip and index fingertip"
    opposition: {finger: index, gap_mm: 15.0}
  power_disk:
    kind: grasp
    description: "10, power disk: fingers and thumb around a disk (no abduction: curled, not spread)"
    fingers: {pinky: wrap_large, ring: wrap_large, middle: wrap_large, index: wrap_large, thumb: wrap_large}
    joints: {left_palm: 60.0, right_palm: 15.0}
  power_sphere:
    kind: grasp
    description: "11, power sphere: palm cupped, fingers and thumb around a ball (no abduction)"
    fingers: {pinky: wrap_medium, ring: wrap_medium, middle: wrap_medium, index: wrap_medium, thumb: wrap_medium}
    joints: {left_palm: 62.0, right_palm: 15.0}
  precision_disk:
    kind: grasp
    description: "12, precision disk: thumb tip 60 mm from the middle fingertip, fingers curved alike"
    opposition: {finger: middle, gap_mm: 60.0}
    fingers: {pinky: cupped, ring: cupped, index: cupped}
  precision_sphere:
    kind: grasp
    description: "13, precision sphere: thumb tip 50 mm from the middle fingertip, fingers cupped"
    opposition: {finger: middle, gap_mm: 50.0}
    fingers: {ring: cupped, index: cupped}
  tripod:
    kind: grasp
    description: "14, tripod: thumb, index and middle fingertips close on a small object"
    opposition: {finger: index, gap_mm: 20.0}
    fingers: {middle: pinch}
  platform:
    kind: grasp
    description: "15, platform (non-prehensile): the hand flat under an object"
    fingers: {pinky: extended, ring: extended, middle: extended, index: extended, thumb: extended}
    joints: {left_palm: 40.0, right_palm: -14.0}
  lateral_pinch:
    kind: grasp
    description: "16, lateral pinch: the thumb pad presses on the side of the curled index (approximated)"
    fingers: {pinky: curled, ring: curled, middle: curled, index: wrap_medium, thumb: press}
    joints: {left_palm: 55.0, right_palm: 15.0}

  # Pinches, ball, hook and palm grasps (paper Fig. 10a, c, d).
  pinch_tissue:
    kind: pinch
    description: two-finger pinch of a tissue between thumb tip and index fingertip
    opposition: {finger: index, gap_mm: 0.1}
  pinch_stick:
    kind: pinch
    description: slender-stick pinch (8 mm) between thumb and index, middle finger behind it
    opposition: {finger: index, gap_mm: 8.0}
    fingers: {middle: pinch}
  ball_thumb_index:
    kind: pinch
    description: a 60 mm ball between thumb and index finger
    opposition: {finger: index, gap_mm: 60.0}
  ball_thumb_middle:
    kind: pinch
    description: a 60 mm ball between thumb and middle finger
    opposition: {finger: middle, gap_mm: 60.0}
  ball_thumb_pinky:
    kind: pinch
    description: a 60 mm ball between thumb and pinky
    opposition: {finger: pinky, gap_mm: 60.0}
  hook_ball_middle:
    kind: grasp
    description: the middle finger curled under a 60 mm ball against the palm, the others straight out of its way
    fingers: {pinky: extended, ring: extended, middle: curled, index: extended, thumb: extended}
  hook_ball_index:
    kind: grasp
    description: the index finger curled under a 60 mm ball against the palm, the others straight out of its way
    fingers: {pinky: extended, ring: extended, middle: extended, index: curled, thumb: extended}
  hook_ball_ring:
    kind: grasp
    description: the ring finger curled under a 60 mm ball against the palm, the others straight out of its way
    fingers: {pinky: extended, ring: curled, middle: extended, index: extended, thumb: extended}
  hook_ball_pinky:
    kind: grasp
    description: the pinky curled under a 60 mm ball against the palm, the others straight out of its way
    fingers: {pinky: curled, ring: extended, middle: extended, index: extended, thumb: extended}
  hook_ball_thumb:
    kind: grasp
    description: the thumb folded under a 60 mm ball against the palm, the fingers straight out of its way
    fingers: {pinky: extended, ring: extended, middle: extended, index: extended, thumb: thumb_across}
  hook_index:
    kind: grasp
    description: single-finger hook (a bag's handle) on the index finger, the others closed
    fingers: {pinky: curled, ring: curled, middle: curled, index: hooked, thumb: thumb_across}
    joints: {left_palm: 50.0}
  palm_grasp:
    kind: palm
    description: palm-only grasp of an 85 mm beaker, the fingers at rest (paper Fig. 10d)
    joints: {left_palm: 66.0, right_palm: 18.0}
  large_wrap_two_finger:
    kind: grasp
    description: two-finger large wrap of a 100 mm bottle (index and middle, thumb opposite)
    fingers: {middle: wrap_large, index: wrap_large, thumb: wrap_large}
    joints: {right_palm: 10.0}

# Sequences: gestures in order, each held hold_s (s) once it has settled; a step may give its own
# hold_s and transition_s. Each sequence is a Trigger service too, answered once the last step has
# settled.
sequences:
  counting:
    description: counting 0 to 9 with the number gestures
    hold_s: 0.5
    steps: [number_0, number_1, number_2, number_3, number_4, number_5, number_6, number_7, number_8, number_9]
  fingertip_rolling:
    description: the thumb tip rolls across the fingertips, index to pinky and back
    hold_s: 0.3
    steps: [thumb_to_index, thumb_to_middle, thumb_to_ring, thumb_to_pinky, thumb_to_ring, thumb_to_middle,
            thumb_to_index]
  pick_and_place:
    description: approach open, close around a 50 mm object, hold it, release, rest
    steps:
      - {gesture: open, hold_s: 0.5}
      - {gesture: medium_wrap, hold_s: 3.0, transition_s: 1.0}
      - {gesture: open, hold_s: 0.5}
      - relax
  carry_ball_middle:
    description: open for a 60 mm ball put against the palm, then curl the middle finger under it
    steps:
      - {gesture: open, hold_s: 0.5}
      - hook_ball_middle
  carry_ball_index:
    description: open for a 60 mm ball put against the palm, then curl the index finger under it
    steps:
      - {gesture: open, hold_s: 0.5}
      - hook_ball_index
  carry_ball_ring:
    description: open for a 60 mm ball put against the palm, then curl the ring finger under it
    steps:
      - {gesture: open, hold_s: 0.5}
      - hook_ball_ring
  carry_ball_pinky:
    description: open for a 60 mm ball put against the palm, then curl the pinky under it
    steps:
      - {gesture: open, hold_s: 0.5}
      - hook_ball_pinky
  carry_ball_thumb:
    description: open for a 60 mm ball put against the palm, then fold the thumb under it
    steps:
      - {gesture: open, hold_s: 0.5}
      - hook_ball_thumb
  pick_tissue:
    description: open for a tissue put between thumb and index, then pinch it
    steps:
      - {gesture: open, hold_s: 0.5}
      - pinch_tissue
