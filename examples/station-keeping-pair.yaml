# Two BlueROVs (preset bluerov-tank) welded side by side at their ports hold station in a 0.2 m/s current
# flowing towards the north-east, then move 1.5 m north and turn 90 deg, under the assembly LQR built from the generated
# composite model (murkit.assembly). The pair is a standard-BlueROV2 assembly: rank 5, pitch only together
# with surge (see `murkit.assembly.allocation.actuation_report`).
murkit: 1
name: station-keeping-pair
environment: {current: [0.1414, 0.1414, 0.0]}
modules:
  v1: {preset: bluerov-tank, position: [0, 0, 1.0]}
  v2: {preset: bluerov-tank, position: [0, 0.338, 1.0]}
connections:
  - {between: [v1, v2], ports: [starboard, port]}
controller:
  type: lqr
  period: 0.05
  waypoints:
    - {position: [0, 0.169, 1.0], hold: 8}
    - {position: [1.5, 0.169, 1.0], yaw_deg: 90, hold: 6}
  speed: 0.2
  yaw_rate_deg: 10
  gains: auto
  allocation: {method: qp}
simulation: {duration: 30.0, dt: 0.01, output_every: 5}
