# murkit preset: the test module of the multi-body verification cases (spec 02, spec 06 table P1).
murkit: 1
name: test-module
description: >-
  Test module of the source's multi-body verification cases (two modules joined by a rod; hydrostatic
  pendulum and open-loop manoeuvre). Not a physical vehicle: a near point mass with small rotational inertia.
configuration: passive test module (no thrusters)
water: fresh
sources:
  - "murkit spec 06, table P1 (the source's verification-case module; spec 02 'Reference scenarios')"
notes: >-
  'measured' here means "stated by the source": the values are the definition of the verification module.
  The hull box size is for display only.
mass: {value: 20.0, status: measured, source: "table P1"}
inertia: {value: [0.001, 0.001, 0.001], status: measured, source: "table P1 (Ixx, Iyy, Izz)"}
added_mass:
  value: [2.5, 2.5, 2.5, 0.0005, 0.0005, 0.0005]
  status: measured
  source: "table P1"
linear_damping:
  value: [5.0, 5.0, 5.0, 0.001, 0.001, 0.001]
  status: measured
  source: "table P1"
quadratic_damping:
  value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  status: measured
  source: "table P1 ('none')"
r_b: {value: [0.0, 0.0, -0.1], status: measured, source: "table P1 (CoB 0.1 m above the CoM)"}
buoyancy: {neutral: true, status: measured, source: "table P1 ('neutrally buoyant')"}
size:
  value: [0.2, 0.2, 0.2]
  status: assumed
  source: "not in the source; a 0.2 m cube for the 3-D replay only"
