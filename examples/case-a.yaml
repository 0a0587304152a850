# Source verification case A (spec 02): two Table-P1 modules joined by a massless rod of length l = 1 m whose
# midpoint is the common point; B is rolled 90 deg about its x-axis. Only restoring forces act: A's roll heads to
# -45 deg and B's to +45 deg. For other rod lengths l, set B's position to [0, l, 0], point_A to [0, l/2, 0]
# and point_B to [0, 0, l/2].
murkit: 1
name: case-a
environment: {g: 9.81, rho: 1000.0}
modules:
  A: {preset: test-module, position: [0, 0, 0], quaternion: [1, 0, 0, 0]}
  B: {preset: test-module, position: [0, 1.0, 0], euler_deg: [90, 0, 0]}
connections:
  - {between: [A, B], point_A: [0, 0.5, 0], point_B: [0, 0, 0.5]}
simulation: {duration: 30.0, dt: 0.01, integrator: rk4, output_every: 5}
