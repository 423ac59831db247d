# Geometry of the hand's segment tree (conventions: src/osor_msgs_py/layout.py).
#
# Segment frames: x distal along the segment, z out of the back of the hand, y = z cross x.
# Joint j: R_child = R_parent * A_j * rot_y(angle_j); A_j is given here as intrinsic
# yaw-pitch-roll (z-y'-x'') in degrees. Positive angles flex toward the palm.

# World from palm base. Palm down, back of the hand up: gravity is -z in the palm base frame.
palm_base_yaw_pitch_roll_deg: [0.0, 0.0, 0.0]

joint_attach_yaw_pitch_roll_deg:
  # The palm actuators fold about hinges along the palm's x axis, so their joint frames are turned
  # by -90 deg (left, pinky side) and +90 deg (right, thumb side) about z.
  left_palm: [-90.0, 0.0, 0.0]
  right_palm: [90.0, 0.0, 0.0]
  # Fingers on the left palm undo its -90 deg turn; the rest is the interdigital splay
  # (paper Sec. IV: about 10 deg pinky-ring, 5 deg ring-middle, 6 deg middle-index).
  pinky_proximal: [75.0, 0.0, 0.0]
  ring_proximal: [85.0, 0.0, 0.0]
  middle_proximal: [0.0, 0.0, 0.0]
  index_proximal: [6.0, 0.0, 0.0]
  # The thumb leaves the right palm at 45 deg toward the fingers.
  thumb_proximal: [-45.0, 0.0, 0.0]
  pinky_distal: [0.0, 0.0, 0.0]
  ring_distal: [0.0, 0.0, 0.0]
  middle_distal: [0.0, 0.0, 0.0]
  index_distal: [0.0, 0.0, 0.0]
  thumb_distal: [0.0, 0.0, 0.0]
