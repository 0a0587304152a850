# murkit preset: the aluminium connector bracket between two BlueROVs (spec 06 table P5, spec 04).
murkit: 1
name: bluerov-bracket
description: >-
  Aluminium connector bracket joining two BlueROVs side by side in the source's validation runs, modelled as
  a passive module between them. Planar coefficients from the source (CFD drag, boundary-element added
  mass); everything else assumed and labelled.
configuration: passive connector bracket (no thrusters)
water: fresh
sources:
  - "murkit spec 06, table P5 (the source's bracket: CFD drag, boundary-element added mass; surge, sway, yaw only)"
  - "murkit spec 04, 'Validation experiments of the source' (two BlueROVs joined side by side; marker offset p_Q = [0.2415, -0.165, 0] m)"
notes: >-
  Geometry. Modelled as a flat aluminium plate across the gap between the vehicles: span L along y, height h
  along z, thickness t along x (facing the flow in surge). Strip theory for a plate in normal flow gives
  X_udot = rho (pi/4) h^2 L and N_rdot = X_udot L^2 / 12, so table P5's own added masses fix
  L = sqrt(12 x 0.025 / 1.52) = 0.444 m and h = sqrt(4 x 1.52 / (1000 pi 0.444)) = 0.066 m. The ports sit at
  the plate's ends, y = -+0.222 m. Joined as [port vehicle].starboard -> bracket.port and
  bracket.starboard -> [starboard vehicle].port (bluerov-tank ports at the 0.169 m half-width), the vehicles'
  CoMs are 0.338 + 0.444 = 0.782 m apart. Spec 04's marker offset p_Q = [0.2415, -0.165, 0] m cannot be the
  offset from the pair's CoM of a marker on a vehicle's centre line (that needs CoMs 0.330 m apart, less than
  one vehicle width); it matches a marker at the front-port corner of the vehicle it is measured on (half
  length 0.2285 m + 13 mm of mount, half-width 0.169 m - 4 mm), which does not involve the bracket length,
  so the bracket's own data fix it. Mass: a 10 mm plate (assumed) of aluminium (2700 kg/m^3):
  V = 0.444 x 0.066 x 0.010 = 2.93e-4 m^3, m = 0.79 kg; inertia of that plate about its centre. The
  unmeasured heave, roll and pitch coefficients are set to zero (the bracket adds nothing there; the
  vehicles' own terms dominate and the validation runs are planar).
mass:
  value: 0.79
  status: assumed
  source: "not in the source; 10 mm aluminium plate of the span and height derived from table P5 (see notes)"
inertia:
  value: [0.0133, 0.000294, 0.0130]
  status: assumed
  source: "thin plate 0.444 x 0.066 x 0.010 m of 0.79 kg about its centre: m(L^2+h^2)/12, m(h^2+t^2)/12, m(L^2+t^2)/12"
added_mass:
  source: "table P5 (boundary elements)"
  surge: {value: 1.52, status: measured}
  sway: {value: 0.517, status: measured}
  heave: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  roll: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  pitch: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  yaw: {value: 0.025, status: measured}
linear_damping:
  source: "table P5 (CFD)"
  surge: {value: 0.0, status: measured}
  sway: {value: 0.26, status: measured}
  heave: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  roll: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  pitch: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  yaw: {value: 4.64, status: measured}
quadratic_damping:
  source: "table P5 (CFD)"
  surge: {value: 17.96, status: measured}
  sway: {value: 14.09, status: measured}
  heave: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  roll: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  pitch: {value: 0.0, status: assumed, source: "not in the source (planar data); zero assumed"}
  yaw: {value: 0.11, status: measured}
r_b:
  value: [0.0, 0.0, 0.0]
  status: assumed
  source: "uniform plate: CoB at the CoM (assumed)"
buoyancy:
  volume: 2.93e-4
  status: assumed
  source: "volume of the assumed 0.444 x 0.066 x 0.010 m plate (net weight in fresh water about 4.9 N, carried by the vehicles)"
size:
  value: [0.010, 0.444, 0.066]
  status: assumed
  source: "the assumed plate (thickness x span x height), see notes"
ports:
  status: derived
  rule: "strip theory of a flat plate: span L = sqrt(12 N_rdot / X_udot) from table P5; ports at y = -+L/2"
  source: "table P5 added masses; see notes"
  items:
    port: {position: [0.0, -0.222, 0.0], normal: [0.0, -1.0, 0.0]}
    starboard: {position: [0.0, 0.222, 0.0], normal: [0.0, 1.0, 0.0]}
