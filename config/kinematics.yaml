# Geometry of the hand's segment tree (conventions: src/osor_msgs_py/layout.py).
#
# Segment frames: x distal along the segment, z out of the back of the hand, y = z cross x.
# Joint j: R_child = R_parent * A_j * rot_y(angle_j); A_j is given here as intrinsic
# yaw-pitch-roll (z-y'-x'') in degrees. Positive angles flex toward the palm.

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
  # The thumb leaves the right palm at 60 deg toward the fingers, rolled 50 deg about its own axis
  # so that it flexes across the palm toward the fingertips (the oppositions of paper Fig. 9b).
  thumb_proximal: [-60.0, 0.0, -50.0]
  pinky_distal: [0.0, 0.0, 0.0]
  ring_distal: [0.0, 0.0, 0.0]
  middle_distal: [0.0, 0.0, 0.0]
  index_distal: [0.0, 0.0, 0.0]
  thumb_distal: [0.0, 0.0, 0.0]

# Hinge of each joint in its parent segment's frame (mm): the palm base origin is at the wrist; a
# palm joint's hinge lies along the palm's x axis, a finger's at the knuckle of its palm segment, a
# distal joint's at the end of the proximal segment (adult-hand sizes, paper Sec. II).
joint_origin_mm:
  left_palm: [45.0, -20.0, 0.0]
  right_palm: [30.0, 20.0, 0.0]
  pinky_proximal: [10.0, 40.0, 0.0]
  ring_proximal: [-8.0, 43.0, 0.0]
  middle_proximal: [90.0, 5.0, 0.0]
  index_proximal: [88.0, 22.0, 0.0]
  thumb_proximal: [25.0, 5.0, 0.0]
  pinky_distal: [35.0, 0.0, 0.0]
  ring_distal: [42.0, 0.0, 0.0]
  middle_distal: [45.0, 0.0, 0.0]
  index_distal: [42.0, 0.0, 0.0]
  thumb_distal: [40.0, 0.0, 0.0]

# Each IMU's position on its segment (mm, segment frame): on the back of the segment (+z).
imu_position_mm:
  palm_base: [45.0, 0.0, 8.0]
  left_palm: [15.0, 0.0, 6.0]
  right_palm: [15.0, 0.0, 6.0]
  pinky_proximal: [17.0, 0.0, 6.0]
  pinky_distal: [15.0, 0.0, 6.0]
  ring_proximal: [21.0, 0.0, 6.0]
  ring_distal: [15.0, 0.0, 6.0]
  middle_proximal: [22.0, 0.0, 6.0]
  middle_distal: [15.0, 0.0, 6.0]
  index_proximal: [21.0, 0.0, 6.0]
  index_distal: [15.0, 0.0, 6.0]
  thumb_proximal: [20.0, 0.0, 6.0]
  thumb_distal: [15.0, 0.0, 6.0]

# How each IMU chip sits on its segment: segment-from-sensor rotation as intrinsic yaw-pitch-roll
# (deg). IMU samples on the wire and on /osor/imu/<name> are in the sensor frame; the estimator
# turns them into segment frames with these (or with a calibration that refines them).
imu_mounting_yaw_pitch_roll_deg:
  palm_base: [180.0, 0.0, 0.0]
  left_palm: [90.0, 0.0, 0.0]
  right_palm: [-90.0, 0.0, 0.0]
  pinky_proximal: [90.0, 0.0, 0.0]
  pinky_distal: [90.0, 0.0, 180.0]
  ring_proximal: [90.0, 0.0, 0.0]
  ring_distal: [90.0, 0.0, 180.0]
  middle_proximal: [90.0, 0.0, 0.0]
  middle_distal: [90.0, 0.0, 180.0]
  index_proximal: [90.0, 0.0, 0.0]
  index_distal: [90.0, 0.0, 180.0]
  thumb_proximal: [0.0, 0.0, 90.0]
  thumb_distal: [0.0, 0.0, 0.0]

# Half the thickness of every segment around its hinge-to-hinge line (mm): the simulated hand's
# contact geometry, and how far below the tip a fingertip's pad lies (HandKinematics.fingertip_pads).
segment_radius_mm: 9.0

# Each fingertip, the end of its distal segment's line, in that segment's frame (mm).
fingertip_mm:
  pinky: [22.0, 0.0, 0.0]
  ring: [26.0, 0.0, 0.0]
  middle: [28.0, 0.0, 0.0]
  index: [26.0, 0.0, 0.0]
  thumb: [30.0, 0.0, 0.0]
