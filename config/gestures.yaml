# Gestures of the OSOR hand as joint-angle targets (src/osor_gestures).
#
# Angles are degrees of flexion from straight (0 = flat, positive toward the palm). The vented
# hand rests at its printed pre-bend (about 45 deg per finger joint, config/actuators.yaml), and
# a joint a gesture does not mention rests too. Each gesture becomes the Trigger service
# /osor/gestures/<name>; the AOB model's coupled inverse turns it into 12 pressures.
#
# Reach of the nominal hand over -50..140 kPa (proximal, distal joint):
#   pinky, ring 27..93, 20..105; middle, index 18..93, 7..105; thumb 1..93, -16..105;
#   left palm 40..68; right palm -20..21.
# A finger's distal line also inflates its proximal segment's ventilation chamber, so a fully
# curled distal joint pulls the proximal joint to at least ~70 deg: no posture can be "hooked"
# with a straight proximal joint.

postures:            # per-finger shapes: proximal and distal joint angle, deg
  extended: {proximal: 32.0, distal: 25.0}      # vacuum straightens the finger (a margin inside every digit's reach)
  curled: {proximal: 80.0, distal: 92.0}        # closed into the palm, a margin inside every print's reach
  hooked: {proximal: 72.0, distal: 98.0}        # distal joint closed (a margin inside its reach), proximal as open as it can be
  pinch: {proximal: 62.0, distal: 70.0}         # fingertip toward the thumb tip
  thumb_across: {proximal: 80.0, distal: 85.0}  # thumb folded over the palm

gestures:
  relax:
    description: every chamber vented; the hand rests at its printed pre-bend
  open:
    description: all fingers straightened by vacuum, palm flat
    fingers: {pinky: extended, ring: extended, middle: extended, index: extended, thumb: extended}
    joints: {left_palm: 40.0, right_palm: -14.0}
  fist:
    description: all fingers closed, thumb over them, palm cupped
    fingers: {pinky: curled, ring: curled, middle: curled, index: curled, thumb: thumb_across}
    joints: {left_palm: 60.0, right_palm: 15.0}

  # Chinese number gestures 0-9 (paper Fig. 9c).
  number_0:
    description: "零: closed fist"
    fingers: {pinky: curled, ring: curled, middle: curled, index: curled, thumb: thumb_across}
    joints: {left_palm: 60.0, right_palm: 15.0}
  number_1:
    description: "一: index finger up"
    fingers: {pinky: curled, ring: curled, middle: curled, index: extended, thumb: thumb_across}
    joints: {left_palm: 55.0, right_palm: 15.0}
  number_2:
    description: "二: index and middle fingers up"
    fingers: {pinky: curled, ring: curled, middle: extended, index: extended, thumb: thumb_across}
    joints: {left_palm: 55.0, right_palm: 15.0}
  number_3:
    description: "三: index, middle and ring fingers up, thumb holds the pinky"
    fingers: {pinky: curled, ring: extended, middle: extended, index: extended, thumb: thumb_across}
    joints: {left_palm: 50.0, right_palm: 15.0}
  number_4:
    description: "四: four fingers up, thumb folded across the palm"
    fingers: {pinky: extended, ring: extended, middle: extended, index: extended, thumb: thumb_across}
    joints: {left_palm: 40.0, right_palm: 15.0}
  number_5:
    description: "五: open hand"
    fingers: {pinky: extended, ring: extended, middle: extended, index: extended, thumb: extended}
    joints: {left_palm: 40.0, right_palm: -14.0}
  number_6:
    description: "六: thumb and pinky out, the rest closed"
    fingers: {pinky: extended, ring: curled, middle: curled, index: curled, thumb: extended}
    joints: {left_palm: 40.0, right_palm: -14.0}
  number_7:
    description: "七: thumb, index and middle fingertips pinched together"
    fingers: {pinky: curled, ring: curled, middle: pinch, index: pinch, thumb: pinch}
    joints: {left_palm: 55.0, right_palm: 15.0}
  number_8:
    description: "八: thumb and index finger out (an L)"
    fingers: {pinky: curled, ring: curled, middle: curled, index: extended, thumb: extended}
    joints: {left_palm: 55.0, right_palm: -14.0}
  number_9:
    description: "九: index finger hooked, the rest closed"
    fingers: {pinky: curled, ring: curled, middle: curled, index: hooked, thumb: thumb_across}
    joints: {left_palm: 55.0, right_palm: 15.0}
