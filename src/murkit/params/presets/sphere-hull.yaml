# murkit preset: spherical hull without thruster (spec 06 table P3).
murkit: 1
name: sphere-hull
description: >-
  Spherical hull without thruster, used in the source's hydrostatic (free-decay) tests, where two hulls were
  joined by a 0.596 m, 0.5 kg metal rod with hull B rolled 90 degrees about its x axis relative to hull A.
configuration: passive spherical hull (no thrusters)
water: fresh
sources:
  - "murkit spec 06, table P3 (the source's hydrostatic tests of the spherical hulls)"
  - "murkit spec 06, table P2 (mass, inertia and CoB, taken over as assumptions)"
notes: >-
  The source does not restate mass, inertia or CoB for this hull: P2's values are the working assumption,
  as spec 06 asks. The rod of the two-hull test (0.596 m, 0.5 kg) is not part of this preset: a scenario
  models it (e.g. as a third, passive module or a rigid connection). The linear drag does not follow the
  0.16 x quadratic rule (0.67 vs 0.608): kept as tabulated.
# Table P2's inertia violates the rigid-body triangle inequality (Ixx + Izz = 0.15 < Iyy = 0.16 kg m^2), which
# murkit refuses unless the preset says why it keeps it (as sphere-thruster does, for the same numbers).
inertia_triangle_waiver: >-
  spec 06 table P2's inertia as tabulated (taken over as the assumption spec 06 asks for): Ixx + Izz = 0.15 <
  Iyy = 0.16 kg m^2, which no rigid body has; kept so that the spec's numbers are reproduced exactly
mass: {value: 14.3, status: assumed, source: "not in the source; table P2's mass (spec 06 asks to take P2's)"}
inertia: {value: [0.13, 0.16, 0.02], status: assumed, source: "not in the source; table P2's inertia"}
added_mass:
  value: [7.06, 7.06, 7.06, 0.0, 0.0, 0.0]
  status: measured
  source: "table P3"
linear_damping:
  value: [0.67, 0.67, 0.67, 0.048, 0.048, 0.048]
  status: measured
  source: "table P3"
quadratic_damping:
  value: [3.8, 3.8, 3.8, 0.0082, 0.0082, 0.0082]
  status: measured
  source: "table P3"
r_b:
  value: [0.0, 0.0, -0.0114]
  status: assumed
  source: "not in the source; table P2's BG_z (CoB 11.4 mm above the CoM). The source's free-decay fit identifies r_b,y and r_b,z (spec 03 item 6)"
buoyancy: {neutral: true, status: assumed, source: "not in the source; neutral assumed"}
size:
  value: [0.3, 0.3, 0.3]
  status: assumed
  source: "Ø30 cm, the larger hull the source names (display only)"
