# murkit preset: BlueROV2 Heavy, the PhD-thesis parameter set of spec 07 item 2.
murkit: 1
name: bluerov2-heavy-wu2018
description: >-
  BlueROV2 Heavy (8 thrusters) parameter set of a 2018 thesis (spec 07 item 2): rigid-body, added-mass and
  damping values with the thesis' thruster configuration matrix. CoG 0.02 m below the body origin, moved to
  the CoM on loading.
configuration: "BlueROV2 Heavy (8 thrusters: 4 vectored horizontal, 4 vertical)"
water: unknown
sources:
  - "C.-J. Wu, 2018 thesis on 6-DoF modelling and control of a BlueROV2 Heavy (Flinders University), as reproduced in murkit spec 07 item 2; check the original before relying on details"
  - "murkit spec 07, 'Thruster layout' (configuration matrix of the same thesis set)"
notes: >-
  The file is written in the thesis' body frame (origin 0.02 m above the CoG: r_g = [0, 0, 0.02]); the loader
  moves the origin to the CoM, shifting r_b and the thruster positions by -r_g. The inertia is read as about
  that origin (the thesis gives r_g and I in the same frame, Fossen-style) and moved to the CoM by the
  parallel-axis theorem (Ixx, Iyy drop by m 0.02^2 = 0.0046). Hydrodynamic coefficients are kept as given
  (coupling from moving their reference point by 2 cm is neglected). Displaced volume from B = 114.8 N at
  rho = 1000 kg/m^3, g = 9.81 m/s^2: V = 114.8 / 9810 = 0.0117023 m^3 (in sea water, 1025 kg/m^3, the same
  volume gives B = 117.7 N). W = 112.8 N matches m g = 11.5 x 9.81 = 112.8 N. The thesis gives the CoB only
  through B: r_b = 0 (at the body origin) is assumed, which puts the CoB 0.02 m above the CoM.
mass: {value: 11.5, status: measured, source: "thesis set, spec 07 item 2 (W = 112.8 N)"}
r_g: {value: [0.0, 0.0, 0.02], status: measured, source: "thesis set, spec 07 item 2: CoG 0.02 m below the body origin"}
inertia_about: origin
inertia: {value: [0.16, 0.16, 0.16], status: measured, source: "thesis set, spec 07 item 2 (about the body origin; see notes)"}
added_mass:
  value: [5.5, 12.7, 14.57, 0.12, 0.12, 0.12]
  status: measured
  source: "thesis set, spec 07 item 2"
linear_damping:
  value: [4.03, 6.22, 5.18, 0.07, 0.07, 0.07]
  status: measured
  source: "thesis set, spec 07 item 2"
quadratic_damping:
  value: [18.18, 21.66, 36.99, 1.55, 1.55, 1.55]
  status: measured
  source: "thesis set, spec 07 item 2"
r_b:
  value: [0.0, 0.0, 0.0]
  status: assumed
  source: "not given by the set; CoB at the body origin assumed (0.02 m above the CoM after the shift)"
buoyancy:
  volume: 0.0117023
  status: derived
  rule: "volume-from-buoyancy: V = B / (rho g) with B = 114.8 N, rho = 1000 kg/m^3, g = 9.81 m/s^2"
  source: "thesis set, spec 07 item 2 (B = 114.8 N)"
size:
  value: [0.457, 0.575, 0.254]
  status: assumed
  source: "Blue Robotics' published BlueROV2 Heavy dimensions (length x width x height), for display"
nominal_voltage: {value: 14.8, status: assumed, source: "not in the parameter set: the BlueROV2's 4S lithium-ion battery (Blue Robotics, 14.8 V nominal); the source's thrust law has no voltage dependence and ignores it"}
thrusters:
  status: derived
  rule: "configuration-matrix: each column [t; p x t] of spec 07 solved for t and a point on its line of action (horizontal x, y at the frame positions spec 07 quotes; vertical z = 0, which the matrix cannot fix)"
  source: "spec 07 'Thruster layout' (the thesis' matrix, about the body origin); column signs (propeller handedness) kept"
  model:
    type: t200
    reverse_ratio: 0.7
    status: assumed
    source: "not in the thesis set: the T200 maps of table P6 / spec 03 with reverse_ratio 0.7 (spec 07: about 30 % less thrust in reverse)"
  pwm_min_us: 1100.0
  pwm_max_us: 1900.0
  items:
    - {name: t1, position: [0.156, 0.111, 0.085], direction: [0.707, -0.707, 0.0]}
    - {name: t2, position: [0.156, -0.111, 0.085], direction: [0.707, 0.707, 0.0]}
    - {name: t3, position: [-0.156, 0.111, 0.085], direction: [-0.707, -0.707, 0.0]}
    - {name: t4, position: [-0.156, -0.111, 0.085], direction: [-0.707, 0.707, 0.0]}
    - {name: t5, position: [0.12, 0.218, 0.0], direction: [0.0, 0.0, -1.0]}
    - {name: t6, position: [0.12, -0.218, 0.0], direction: [0.0, 0.0, 1.0]}
    - {name: t7, position: [-0.12, 0.218, 0.0], direction: [0.0, 0.0, 1.0]}
    - {name: t8, position: [-0.12, -0.218, 0.0], direction: [0.0, 0.0, -1.0]}
