# Quasi-static response of each joint to its chamber's gauge pressure.
#
# angle = rest angle + change(p); the change goes through the knots below (piecewise linear,
# strictly increasing, 0 at 0 kPa) and saturates beyond the end knots.
# A joint uses the entry named after it if there is one, else the entry of its chamber kind
# (finger_proximal, finger_distal, palm).
#
# Source: the AOB quasi-static model of ../shared/design/aob_model.md, section 12 (golden values):
# finger proximal = AOB-D with both chambers at p, finger distal = AOB-S, palms from V12/V13.
# The AOB model of issue 3 replaces these knots with tables it computes.

rest_angle_deg:          # the printed pre-bend: the pose of the vented hand (paper Sec. IV, Table S8)
  finger_proximal: 45.0  # fingers rest at ~90 deg in total (paper Sec. V-B: 88-93 deg), split 45/45
  finger_distal: 45.0
  left_palm: 42.0        # the left palm moves 40 -> 68 deg over -50..140 kPa (paper Sec. V-B)
  right_palm: 0.0        # the right palm moves -20 -> 20 deg (paper Sec. V-B)

responses:
  finger_proximal:
    pressure_kpa: [-50.0, 0.0, 25.0, 50.0, 100.0, 140.0]
    angle_deg:    [-24.610, 0.0, 10.734, 20.509, 37.193, 47.895]
  finger_distal:
    pressure_kpa: [-50.0, -25.0, 0.0, 25.0, 50.0, 75.0, 100.0, 120.0, 140.0]
    angle_deg:    [-33.865, -16.406, 0.0, 14.387, 27.117, 38.173, 47.578, 53.956, 59.381]
  right_palm:            # travel stop near +26 deg (aob_model.md V12)
    pressure_kpa: [-50.0, 0.0, 50.0, 100.0, 140.0]
    angle_deg:    [-14.9, 0.0, 17.0, 26.05, 26.3]
  left_palm:             # stop at -2 deg gives its 28 deg range (aob_model.md V13)
    pressure_kpa: [-50.0, 0.0, 50.0, 100.0, 140.0]
    angle_deg:    [-2.0, 0.0, 17.0, 26.05, 26.5]
