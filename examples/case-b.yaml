# Source verification case B (spec 02): two Table-P1 modules side by side 1 m apart, same attitude, constant
# surge force 1 N on both. Here B's surge damping X_u is raised to 15 kg/s (the source ran 5, 10 and 15): the
# pair turns towards B's side.
murkit: 1
name: case-b
modules:
  A: {preset: test-module, position: [0, 0, 0]}
  B: {preset: test-module, position: [0, 1.0, 0], overrides: {linear_damping: [15, 5, 5, 0.001, 0.001, 0.001]}}
connections:
  - {between: [A, B], point_A: [0, 0.5, 0], point_B: [0, -0.5, 0]}
inputs:
  A: {wrench: [1, 0, 0, 0, 0, 0]}
  B: {wrench: [1, 0, 0, 0, 0, 0]}
simulation: {duration: 30.0, dt: 0.01, output_every: 5}
