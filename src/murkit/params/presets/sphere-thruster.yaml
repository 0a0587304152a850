# murkit preset: spherical module with one hull-mounted thruster (spec 06 table P2).
murkit: 1
name: sphere-thruster
description: >-
  Spherical module (tank-tested hull) with one hull-mounted T200 thruster along surge; hydrodynamic
  coefficients from CFD in the source, thrust from a static PWM map fitted on the hull.
configuration: spherical hull with 1 hull-mounted T200 (surge)
water: fresh
sources:
  - "murkit spec 06, table P2 (the source's spherical modules, Ø25/Ø30 cm hulls; coefficients from CFD)"
  - "murkit spec 03, 'Simpler static maps' (hull-mounted T200: K_L = 3.123e-2 N/us, K_Q = 2.52e-4 N/us^2, R^2 = 0.992)"
notes: >-
  'measured' means stated by the source (CFD for the hull coefficients). The source's BG_z = -0.0114 m is
  read as the z coordinate of the CoB relative to the CoM in the z-down body frame, i.e. the CoB 11.4 mm
  above the CoM (r_b = [0, 0, -0.0114]); the opposite reading would make a tank-tested hull statically
  unstable in roll and pitch. The translational linear drag entries equal 0.16 x quadratic (spec 01 rule) to
  the table's rounding. The rotational linear entries do NOT follow from the table's damping ratio zeta = 0.02
  by the spec-01 rule D_L = 2 zeta m sqrt(r/(m + m_a)) with r = B BG_z (that gives 0.018 for roll and pitch,
  against 0.05 and 0.0353), so they are kept as tabulated. The inertia violates the rigid-body triangle
  inequality (Ixx + Izz = 0.15 < Iyy = 0.16); kept as tabulated, which 'inertia_triangle_waiver' declares.
# murkit refuses principal moments that no rigid body has (I1 <= I2 + I3) unless the preset says why it keeps
# them. Table P2's are kept as the source gives them: the spec's tables are the reference of the tests, and no
# correction is implied by the source (the 0.01 kg m^2 excess may be a typo in any of the three moments).
inertia_triangle_waiver: >-
  spec 06 table P2 as tabulated: Ixx + Izz = 0.15 < Iyy = 0.16 kg m^2 (no rigid body has these principal
  moments); kept so that the spec's numbers are reproduced exactly
mass: {value: 14.3, status: measured, source: "table P2"}
inertia: {value: [0.13, 0.16, 0.02], status: measured, source: "table P2 (Ixx, Iyy, Izz)"}
added_mass:
  value: [6.49, 8.1, 7.41, 0.0074, 0.0317, 0.0453]
  status: measured
  source: "table P2 (CFD)"
linear_damping:
  source: "table P2"
  surge: {value: 0.61, status: derived, rule: linear-from-quadratic}
  sway: {value: 3.0, status: derived, rule: linear-from-quadratic}
  heave: {value: 1.9, status: derived, rule: linear-from-quadratic}
  roll: {value: 0.05, status: measured, source: "table P2 (not reproducible from zeta = 0.02 by the spec-01 rule; see notes)"}
  pitch: {value: 0.0353, status: measured, source: "table P2 (not reproducible from zeta = 0.02 by the spec-01 rule; see notes)"}
  yaw: {value: 0.0764, status: measured, source: "table P2"}
quadratic_damping:
  value: [3.8, 18.9, 12.1, 0.0082, 0.05, 0.108]
  status: measured
  source: "table P2 (CFD)"
r_b:
  value: [0.0, 0.0, -0.0114]
  status: measured
  source: "table P2, BG_z = -0.0114 m read as the CoB 11.4 mm above the CoM (see notes)"
buoyancy:
  neutral: true
  status: assumed
  source: "not stated in the source; the module is taken as trimmed neutral for the tank tests"
size:
  value: [0.3, 0.3, 0.3]
  status: assumed
  source: "the source names Ø25 and Ø30 cm hulls without saying which carries the thruster; the larger is used (display only)"
nominal_voltage: {value: 14.8, status: assumed, source: "not in the source: a 4S lithium-ion pack (14.8 V nominal, as on the BlueROV2) assumed; the source's static PWM map has no voltage dependence and ignores it"}
thrusters:
  status: assumed
  source: >-
    not in the source: one thruster on the surge axis through the CoM, behind the hull (x = -0.15 m, the
    hull radius). On that axis the position gives no moment, as the source's surge-only tank fit implies.
  model:
    type: pwm-static
    K_L: 3.123e-2
    K_Q: 2.52e-4
    dead_zone_us: 25.0
    neutral_us: 1500.0
    reverse_ratio: 1.0
    status: measured
    source: "spec 03 static PWM map of the hull-mounted T200 (odd in dPWM, so reverse_ratio 1); dead zone 1500 +- 25 us (spec 03)"
  pwm_min_us: 1100.0
  pwm_max_us: 1900.0
  items:
    - {name: t1, position: [-0.15, 0.0, 0.0], direction: [1.0, 0.0, 0.0]}
