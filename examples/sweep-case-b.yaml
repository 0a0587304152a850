# Monte-Carlo sweep of source verification case B (spec 02): two Table-P1 modules side by side 1 m apart, a
# constant surge force of 1 N on each. The source ran B's surge damping X_u at 5, 10 and 15 kg/s; here X_u of B is
# uncertain, uniform in [5, 15] kg/s around 10, and each module's mass is uncertain by 5 % (normal, drawn per
# module). The pair turns towards B's side by an amount set by the damping difference.
#   murkit sweep examples/sweep-case-b.yaml --samples 64
murkit: 1
name: sweep-case-b
modules:
  A: {preset: test-module, position: [0, 0, 0]}
  B: {preset: test-module, position: [0, 1.0, 0], overrides: {linear_damping: [10, 5, 5, 0.001, 0.001, 0.001]}}
connections:
  - {between: [A, B], point_A: [0, 0.5, 0], point_B: [0, -0.5, 0]}
inputs:
  A: {wrench: [1, 0, 0, 0, 0, 0]}
  B: {wrench: [1, 0, 0, 0, 0, 0]}
simulation: {duration: 30.0, dt: 0.01, output_every: 5}
uncertainties:
  seed: 20240601
  parameters:
    - {key: "linear_damping[0]", modules: [B], distribution: uniform, low: -5.0, high: 5.0, relative: false}
    - {key: mass, modules: [A, B], distribution: normal, std: 0.05, relative: true}
  bands: [A.x, A.y, A.yaw, A.u]
  metrics: [final.A.x, final.A.y, final.A.yaw, max.A.u]
