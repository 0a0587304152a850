# Two docked BlueROVs hold station in a 0.2 m/s cross current (water flowing towards the east); at t = 10 s the front-starboard
# horizontal thruster (t1) of v1 dies. The residual between the commanded and the estimated wrench isolates it
# and the allocation is rebuilt without it; summary.json reports the detection time and the tracking error
# before and after the fault.
murkit: 1
name: station-keeping-fault
environment: {current: [0.0, 0.2, 0.0]}
modules:
  v1: {preset: bluerov-tank, position: [0, 0, 1.0]}
  v2: {preset: bluerov-tank, position: [0, 0.338, 1.0]}
connections:
  - {between: [v1, v2], ports: [starboard, port]}
controller:
  type: lqr
  period: 0.05
  setpoint: {position: [0, 0.169, 1.0], yaw_deg: 0}
  detection: {enabled: true, threshold: 0.5, confirm: 0.2}
faults:
  - {at: 10.0, module: v1, thruster: 1, kind: dead}
simulation: {duration: 20.0, dt: 0.01, output_every: 5}
