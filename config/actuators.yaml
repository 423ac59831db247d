# The AOB actuator model of the hand (src/osor_actuator, docs/model.md).
#
# Values and provenance follow ../shared/design/aob_model.md (section 11): [paper] from the paper,
# [assumed] plausible choices, [fitted] tuned so the model reproduces the paper's reported ranges.
# Lengths in mm, angles in deg, stiffness in N m/rad; the loader converts to SI and rejects any
# geometry outside the model's validity domain, naming the key, the value and the reason.

material:
  effective_modulus_mpa: 12.8     # secant modulus of TPU 95A at crease strains of 30-90 % [fitted]
  ssf_coefficient: 0.23           # n, width of the crease bending zone over t [paper]

units:                            # one AOB unit; a segment is m units in series
  finger: {a1: 7.0, a2: 12.3, b1: 25.0, b2: 20.0, h: 7.0, t: 0.8, R: 0.32, m: 3}   # a1, t, R [paper]
  palm: {a1: 7.0, a2: 32.3, b1: 25.0, b2: 40.0, h: 7.0, t: 0.8, R: 0.32, m: 3}     # wider: "increased width" [assumed]

finger:                           # AOB-H: an AOB-D (proximal) in series with an AOB-S (distal)
  actuation_volume_fraction: 0.41 # f_a: gives the distal->proximal coupling CCR_d 33 % [fitted]
  proximal_to_distal_coupling: 0.0142   # chi: gives CCR_p 2.11 % (paper Table 1, ADC-V) [fitted]
  link_lengths_mm: [26.0, 28.0]   # proximal pivot -> distal pivot -> tip [assumed]

digits:                           # closing_factor scales the closing stiffness (fitted to the -50 kPa end points)
  pinky: {closing_factor: 1.315, rest_angle_deg: [45.0, 45.0]}
  ring: {closing_factor: 1.315, rest_angle_deg: [45.0, 45.0]}
  middle: {closing_factor: 0.90, rest_angle_deg: [45.0, 45.0]}
  index: {closing_factor: 0.90, rest_angle_deg: [45.0, 45.0]}
  thumb: {closing_factor: 0.58, rest_angle_deg: [45.0, 45.0]}

palms:                            # passive support structure and travel stops [fitted, V12-V13]
  left_palm: {rest_angle_deg: 42.0, passive_stiffness: 0.40, stop_low_deg: -2.0, stop_high_deg: 26.0}
  right_palm: {rest_angle_deg: -5.5, passive_stiffness: 0.40, stop_high_deg: 26.0}
palm_contact_lever_mm: 35.0       # lever of the palm's blocked-force contact [assumed]

quadrature_order: 16              # Gauss-Legendre points over the Z-wall strips

fast_path:                        # tables the simulator uses (bench/bench_actuator.py measures them)
  pressure_range_kpa: [-80.0, 200.0]
  points: 1001
  interpolation: hermite          # hermite or linear

hysteresis:                       # Prandtl-Ishlinskii play operator on each chamber's pressure [assumed]
  thresholds_kpa: [3.0, 8.0, 15.0]
  weights: [0.2, 0.2, 0.2]
  fade_kpa: 15.0
