# The source's validation morphology (two BlueROVs joined by the aluminium bracket, a passive module) flown by
# the MPC option of the assembly controller (the LQR's augmented linear model, Riccati terminal cost, thrust
# capacity bounds) 1 m north with a 30 deg turn, in a 0.2 m/s current; at 6 s v2's starboard vertical
# thruster loses 70 % of its thrust and is detected from the wrench residual.
murkit: 1
name: station-keeping-mpc
environment: {current: [0.2, 0.0, 0.0]}
modules:
  v1: {preset: bluerov-tank, position: [0, 0, 1]}
  bracket: {preset: bluerov-bracket, position: [0, 0.391, 1]}
  v2: {preset: bluerov-tank, position: [0, 0.782, 1]}
connections:
  - {between: [v1, bracket], ports: [starboard, port]}
  - {between: [bracket, v2], ports: [starboard, port]}
controller:
  type: mpc
  mpc: {horizon: 10}
  waypoints:
    - {position: [1.0, 0.391, 1.0], yaw_deg: 30}
faults:
  - {at: 6.0, module: v2, thruster: t5, kind: weakened, value: 0.3}
simulation: {duration: 12.0, dt: 0.01, output_every: 5}
