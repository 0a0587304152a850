# Closed-loop Monte-Carlo: two docked BlueROVs hold station in a 0.14 m/s current under the hover LQR, which is
# designed for the nominal bluerov-tank preset, while each sample's vehicles carry up to 50 % more or less surge
# and sway added mass and +-20 % heave linear damping than that design assumed (drawn per module). The bands
# show how far the fixed design lets the pair wander; the metrics its final offset.
#   murkit sweep examples/sweep-station-keeping.yaml --samples 32
murkit: 1
name: sweep-station-keeping
environment: {current: [0.1, 0.1, 0.0]}
modules:
  v1: {preset: bluerov-tank, position: [0, 0, 1.0]}
  v2: {preset: bluerov-tank, position: [0, 0.338, 1.0]}
connections:
  - {between: [v1, v2], ports: [starboard, port]}
controller:
  type: lqr
  period: 0.05
  setpoint: {position: [0, 0.169, 1.0], yaw_deg: 0}
simulation: {duration: 20.0, dt: 0.01, output_every: 5}
uncertainties:
  seed: 7
  parameters:
    - {key: "added_mass[0]", modules: [v1, v2], distribution: uniform, low: -0.5, high: 0.5, relative: true}
    - {key: "added_mass[1]", modules: [v1, v2], distribution: uniform, low: -0.5, high: 0.5, relative: true}
    - {key: "linear_damping[2]", modules: [v1, v2], distribution: normal, std: 0.2, relative: true}
  bands: [v1.x, v1.y, v1.z, v1.yaw]
  metrics: [final.v1.x, final.v1.y, max.v1.z]
