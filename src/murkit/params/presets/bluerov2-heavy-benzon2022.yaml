# murkit preset: BlueROV2 Heavy, the open benchmark paper's set of spec 07 item 3. VERIFY BEFORE RELYING ON IT.
murkit: 1
name: bluerov2-heavy-benzon2022
description: >-
  BlueROV2 Heavy (8 thrusters) set of an open benchmark-simulator paper (2022), as reproduced elsewhere:
  verify before relying on it. Large quadratic drag (surge 141) compared with the other sets.
configuration: "BlueROV2 Heavy (8 thrusters: 4 vectored horizontal, 4 vertical)"
water: unknown
sources:
  - "M. von Benzon et al., 'An open-source benchmark simulator: control of a BlueROV2 underwater robot', J. Mar. Sci. Eng., 2022, as reproduced in murkit spec 07 item 3 (second-hand: verify before relying on it)"
  - "murkit spec 07, 'Thruster layout' (thruster geometry of the Heavy from the 2018 thesis set, assumed here)"
notes: >-
  Verify before relying on it: the values come second-hand (spec 07). The displaced volume 0.0134 m^3 gives
  B = 131.5 N in fresh water against W = 132.4 N (0.9 N heavy), 134.8 N in sea water. The thruster layout is
  not part of this set: the Heavy geometry of the 2018 thesis matrix is assumed.
mass: {value: 13.5, status: measured, source: "benchmark set, spec 07 item 3 (second-hand)"}
inertia: {value: [0.26, 0.23, 0.37], status: measured, source: "benchmark set, spec 07 item 3 (second-hand)"}
added_mass:
  value: [6.3567, 7.1206, 18.6863, 0.1858, 0.1348, 0.2215]
  status: measured
  source: "benchmark set, spec 07 item 3 (second-hand)"
linear_damping:
  value: [13.7, 0.0, 33.0, 0.0, 0.8, 0.0]
  status: measured
  source: "benchmark set, spec 07 item 3 (second-hand)"
quadratic_damping:
  value: [141.0, 217.0, 190.0, 1.192, 0.470, 1.500]
  status: measured
  source: "benchmark set, spec 07 item 3 (second-hand)"
r_b: {value: [0.0, 0.0, -0.01], status: measured, source: "benchmark set, spec 07 item 3 (second-hand)"}
buoyancy: {volume: 0.0134, status: measured, source: "benchmark set, spec 07 item 3: displaced volume (second-hand)"}
size:
  value: [0.457, 0.575, 0.254]
  status: assumed
  source: "Blue Robotics' published BlueROV2 Heavy dimensions (length x width x height), for display"
nominal_voltage: {value: 14.8, status: assumed, source: "not in the parameter set: the BlueROV2's 4S lithium-ion battery (Blue Robotics, 14.8 V nominal); the source's thrust law has no voltage dependence and ignores it"}
thrusters:
  status: assumed
  source: "not part of this set: the Heavy layout of the spec-07 matrix (2018 thesis set), taken about this set's CoM; column signs (propeller handedness) kept"
  model:
    type: t200
    reverse_ratio: 0.7
    status: assumed
    source: "not in the set: the T200 maps of table P6 / spec 03 with reverse_ratio 0.7 (spec 07: about 30 % less thrust in reverse)"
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
