# murkit preset: the BlueROV hull of the source's towing-tank tests (spec 06 table P4, spec 07 item 1).
murkit: 1
name: bluerov-tank
description: >-
  Standard BlueROV2 hull of the source's towing-tank tests (surge, heave, pitch measured; sway, roll, yaw
  derived by the spec-01 added-mass-ratio rule), with the mass, buoyancy, inertia and CoB of a widely copied
  NMPC code base (origin unstated, assumed). The set murkit's validation scenarios use.
configuration: "standard BlueROV2 (6 thrusters: 4 vectored horizontal, 2 vertical)"
water: fresh
sources:
  - "murkit spec 06, table P4 (the source's towing-tank identification of the BlueROV hull)"
  - "murkit spec 03, 'Identification from tank experiments' item 4 (fits: surge 34.96|u|u, heave 74.23|w|w + 0.19 w, pitch 0.027|q|q + 0.287 q)"
  - "murkit spec 07, item 1 (mass 11.4 kg, volume 0.0115 m^3, inertia diag(0.21, 0.245, 0.245), CoB 0.1 m above the CoM: a widely copied NMPC code base, origin unstated)"
  - "murkit spec 07, 'Thruster layout' (configuration matrix of the BlueROV2 horizontal thrusters; T200 facts)"
notes: >-
  Roll and yaw quadratic drag (0.084, 0.43) reproduce by the added-mass-ratio rule from the pitch fit
  M_|q|q = 0.027 of spec 03, not from the table's rounded 0.028 (which gives 0.087 and 0.45). The CFD study of
  the same hull disagrees markedly (quadratic [16.41, 46.49, 37.63, 0.164, 0.087, 0.97], linear [2.63, 7.43,
  6.02, 0.014, 0.012, 0.08]); it is not used here. Buoyancy 1000 x 9.81 x 0.0115 = 112.8 N against a weight
  of 111.8 N in fresh water: about 1 N positive.
mass:
  value: 11.4
  status: assumed
  source: "not in the tank source; spec 07 item 1 (NMPC code base, origin unstated)"
inertia:
  value: [0.21, 0.245, 0.245]
  status: assumed
  source: "not in the tank source; spec 07 item 1 (NMPC code base, origin unstated)"
added_mass:
  value: [2.6, 18.5, 13.3, 0.054, 0.0173, 0.28]
  status: measured
  source: "table P4 (the source's values; spec 07 item 1 counts the hull coefficients as measured or ratio-derived)"
linear_damping:
  source: "table P4"
  surge: {value: 0.0, status: measured, source: "table P4; the surge fit has no linear term (spec 03 item 4)"}
  sway: {value: 0.26, status: derived, rule: added-mass-ratio}
  heave: {value: 0.19, status: measured}
  roll: {value: 0.895, status: derived, rule: added-mass-ratio}
  pitch: {value: 0.287, status: measured}
  yaw: {value: 4.64, status: derived, rule: added-mass-ratio}
quadratic_damping:
  source: "table P4"
  surge: {value: 34.96, status: measured}
  sway: {value: 103.25, status: derived, rule: added-mass-ratio}
  heave: {value: 74.23, status: measured}
  roll: {value: 0.084, status: derived, rule: added-mass-ratio, source: "table P4; reproduces from M_|q|q = 0.027 (spec 03 fit), not from the table's 0.028"}
  pitch: {value: 0.028, status: measured, source: "table P4 (the spec-03 fit reports 0.027)"}
  yaw: {value: 0.43, status: derived, rule: added-mass-ratio, source: "table P4; reproduces from M_|q|q = 0.027 (spec 03 fit), not from the table's 0.028"}
r_b:
  value: [0.0, 0.0, -0.1]
  status: assumed
  source: "not in the tank source; spec 07 item 1: CoB 0.1 m above the CoM"
buoyancy:
  volume: 0.0115
  status: assumed
  source: "not in the tank source; spec 07 item 1: displaced volume 0.0115 m^3 (B = rho g V at the scenario's water)"
size:
  value: [0.457, 0.338, 0.254]
  status: assumed
  source: "Blue Robotics' published BlueROV2 dimensions (length x width x height), for display"
nominal_voltage: {value: 14.8, status: assumed, source: "not in the parameter set: the BlueROV2's 4S lithium-ion battery (Blue Robotics, 14.8 V nominal); the source's thrust law has no voltage dependence and ignores it"}
thrusters:
  status: derived
  rule: "configuration-matrix: on the lines of action of spec-07 columns 1-4 (x, y at the BlueROV2 frame positions spec 07 quotes)"
  source: >-
    spec 07 'Thruster layout' (matrix of the Heavy's thesis set; the standard BlueROV2 has the same four
    horizontal thrusters). The matrix is taken as written about this hull's CoM.
  model:
    type: t200
    reverse_ratio: 0.7
    status: measured
    source: "table P6 / spec 03 T200 maps (dead zone 1500 +- 25 us, RPM map, K_T = 0.289 - 0.24 J, D = 0.076 m); reverse_ratio 0.7 from spec 07 ('about 30 % less thrust in reverse')"
  pwm_min_us: 1100.0
  pwm_max_us: 1900.0
  items:
    - {name: t1, position: [0.156, 0.111, 0.085], direction: [0.707, -0.707, 0.0]}
    - {name: t2, position: [0.156, -0.111, 0.085], direction: [0.707, 0.707, 0.0]}
    - {name: t3, position: [-0.156, 0.111, 0.085], direction: [-0.707, -0.707, 0.0]}
    - {name: t4, position: [-0.156, -0.111, 0.085], direction: [-0.707, 0.707, 0.0]}
    - name: t5
      position: [0.0, 0.11, 0.0]
      direction: [0.0, 0.0, -1.0]
      status: assumed
      source: >-
        not in the source: starboard vertical thruster on the side panel at x = 0, y = 0.11 m, z = 0; axis -z,
        the handedness sign of the Heavy's starboard-front vertical (spec 07 column 5)
    - name: t6
      position: [0.0, -0.11, 0.0]
      direction: [0.0, 0.0, 1.0]
      status: assumed
      source: >-
        not in the source: port vertical thruster on the side panel at x = 0, y = -0.11 m, z = 0; axis +z,
        the handedness sign of the Heavy's port-front vertical (spec 07 column 6)
ports:
  status: assumed
  source: >-
    not in the source: docking points on the side panels at the CoM's height, at the half-width 0.169 m of
    the standard BlueROV2 frame (338 mm wide), outward normals along -y (port) and +y (starboard)
  items:
    port: {position: [0.0, -0.169, 0.0], normal: [0.0, -1.0, 0.0]}
    starboard: {position: [0.0, 0.169, 0.0], normal: [0.0, 1.0, 0.0]}
