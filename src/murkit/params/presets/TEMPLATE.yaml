# Template for your own measured vehicle (murkit spec 07 item 4). Copy this file, rename it, replace the
# numbers and the provenance, and load it with `murkit presets my-vehicle.yaml` (to check it) or from a
# scenario with `preset: path/to/my-vehicle.yaml`. Every unknown key is an error. YAML 1.2: `1e3` is a number,
# `yes`/`no` are strings. Units are SI throughout (m, kg, s, rad, N); PWM in microseconds (`_us` keys).
#
# Provenance: every value carries
#   status: measured   stated by the cited source (your measurement, a CFD/BEM computation, a data sheet)
#           derived    computed from other values by a rule; then `rule:` names it (required, and only here).
#                      murkit's spec-01 rules: linear-from-quadratic, damping-ratio, yaw-from-roll,
#                      added-mass-ratio (see murkit.params.ratio_rules); any other rule: describe it in words
#           assumed    not in your source: a working assumption (say which, in `source:`)
#   source: text       the citation or the reason (required)
# A value is written `{value: ..., status: ..., source: ...}`. A 6-vector (order surge, sway, heave, roll,
# pitch, yaw) may instead be written per axis; the group's status/rule/source are the axes' defaults.
murkit: 1                                     # preset format version (required)
name: my-vehicle                              # what scenarios and `murkit presets` call it
description: >-
  One paragraph: what the vehicle is, how its numbers were obtained.
configuration: "standard 6-thruster"          # free text: thruster configuration, ballast, payload ...
water: fresh                                  # fresh | salt | unknown: where the numbers were obtained
sources:                                      # citations as text (at least one)
  - "Our towing-tank campaign, 2025-03, report XYZ"
notes: >-
  Anything a user must know before relying on this set.
# Hydrodynamic coefficients are stored as positive magnitudes (Fossen's X_udot = -5.5 is written 5.5). If
# your source writes them as negative derivatives, copy them as they are and set
#   sign_convention: fossen-negative
# (murkit negates them on loading; a file that mixes signs is refused).
sign_convention: positive-magnitudes
mass: {value: 11.0, status: measured, source: "weighed in air"}              # kg, > 0
# Inertia about the CoM in the body frame (x forward, y starboard, z down), kg m^2: three numbers (the
# diagonal) or a 3x3 symmetric positive-definite matrix. If yours is about the body origin instead of the
# CoM, set `inertia_about: origin` and give `r_g`: murkit applies the parallel-axis theorem. The principal
# moments must satisfy the rigid-body triangle inequality (largest <= sum of the other two, within 1 %); a
# source's tabulated inertia that violates it can only be kept by stating why, e.g.
#   inertia_triangle_waiver: "table X as tabulated: Ixx + Izz < Iyy"
inertia_about: com
inertia:
  value: [[0.20, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.25]]
  status: assumed
  source: "CAD estimate"
# Optional: CoM offset from the body origin your positions are written in (m). murkit moves the origin to the
# CoM: r_b, thruster and port positions are shifted by -r_g. Leave it out if your origin is the CoM.
r_g: {value: [0.0, 0.0, 0.0], status: measured, source: "balance test"}
added_mass:                                   # kg (surge, sway, heave), kg m^2 (roll, pitch, yaw)
  value: [2.5, 18.0, 13.0, 0.05, 0.02, 0.28]
  status: measured
  source: "boundary-element computation, report XYZ"
linear_damping:                               # kg/s, kg m^2/s
  source: "tank fits, report XYZ"
  surge: {value: 0.0, status: measured}
  sway: {value: 0.26, status: derived, rule: added-mass-ratio}
  heave: {value: 0.19, status: measured}
  roll: {value: 0.9, status: derived, rule: added-mass-ratio}
  pitch: {value: 0.29, status: measured}
  yaw: {value: 4.6, status: derived, rule: added-mass-ratio}
quadratic_damping:                            # kg/m, kg m^2
  status: measured                            # group defaults: a bare number (sway) inherits them
  source: "tank fits, report XYZ"
  surge: 35.0
  sway: 100.0
  heave: {value: 74.0, status: measured}
  roll: {value: 0.08, status: derived, rule: added-mass-ratio}
  pitch: {value: 0.03, status: measured}
  yaw: {value: 0.43, status: derived, rule: added-mass-ratio}
r_b:                                          # centre of buoyancy in the body frame, m (z down: above = negative)
  value: [0.0, 0.0, -0.02]
  status: measured
  source: "free-decay fit"
buoyancy:                                     # either a displaced volume (m^3; B = rho g V at the scenario's
  volume: 0.0113                              # water) or `neutral: true` (B = W)
  status: measured
  source: "weighed submerged"
size:                                         # hull box [length, width, height], m (3-D replay only)
  value: [0.46, 0.34, 0.25]
  status: measured
  source: "tape measure"
nominal_voltage:                              # optional: the battery's nominal voltage, V (a scenario's
  value: 14.8                                 # default battery_voltage; only voltage-dependent maps,
  status: measured                            # type power-law, use it)
  source: "battery label"
thrusters:                                    # optional; leave out for a passive module
  status: measured
  source: "frame drawing"
  model:                                      # default thrust model of every thruster below
    type: t200                                # t200 (PropellerMap fields) or pwm-static (StaticPwmMap fields:
    reverse_ratio: 0.7                        #   K_L, K_Q, dead_zone_us, neutral_us, reverse_ratio, time_constant)
    status: measured                          # t200 fields (defaults = table P6): dead_zone_us, neutral_us,
    source: "bollard tests"                   #   rpm_a, rpm_b, rpm_c, kt_alpha0, kt_alpha1, diameter,
  pwm_min_us: 1100                            #   reverse_ratio, time_constant
  pwm_max_us: 1900
  items:                                      # position (m) and thrust axis in the body frame; the axis' sign
    - {name: t1, position: [0.156, 0.111, 0.085], direction: [0.707, -0.707, 0.0]}   # encodes handedness
    - {name: t2, position: [0.156, -0.111, 0.085], direction: [0.707, 0.707, 0.0]}
    - {name: t3, position: [-0.156, 0.111, 0.085], direction: [-0.707, -0.707, 0.0]}
    - {name: t4, position: [-0.156, -0.111, 0.085], direction: [-0.707, 0.707, 0.0]}
    - {name: t5, position: [0.0, 0.11, 0.0], direction: [0.0, 0.0, -1.0]}
    - name: t6                                # an item may override model, pwm limits and provenance
      position: [0.0, -0.11, 0.0]
      direction: [0.0, 0.0, 1.0]
      status: assumed
      source: "position not measured yet"
ports:                                        # optional named docking points (scenario `ports: [a, b]`)
  status: measured
  source: "frame drawing"
  items:
    port: {position: [0.0, -0.17, 0.0], normal: [0.0, -1.0, 0.0]}        # m; outward normal
    starboard: {position: [0.0, 0.17, 0.0], normal: [0.0, 1.0, 0.0]}
