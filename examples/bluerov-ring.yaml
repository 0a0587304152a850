# A ring of four BlueROVs (a loop: redundant constraints, solved through the pseudo-inverse), each rotated 90 deg
# from the previous one, welded at the midpoints between neighbours. The first vehicle pushes forward.
murkit: 1
name: bluerov-ring
modules:
  r0: {preset: bluerov-tank, position: [0, 0, 0], euler_deg: [0, 0, 0]}
  r1: {preset: bluerov-tank, position: [0.8, 0, 0], euler_deg: [0, 0, 90]}
  r2: {preset: bluerov-tank, position: [0.8, 0.8, 0], euler_deg: [0, 0, 180]}
  r3: {preset: bluerov-tank, position: [0, 0.8, 0], euler_deg: [0, 0, -90]}
connections:
  - {between: [r0, r1], point_r0: [0.4, 0, 0], point_r1: [0, 0.4, 0]}
  - {between: [r1, r2], point_r1: [0.4, 0, 0], point_r2: [0, 0.4, 0]}
  - {between: [r2, r3], point_r2: [0.4, 0, 0], point_r3: [0, 0.4, 0]}
  - {between: [r3, r0], point_r3: [0.4, 0, 0], point_r0: [0, 0.4, 0]}
inputs:
  r0: {pwm: [1650, 1650, 1350, 1350, 1500, 1500]}
simulation: {duration: 10.0, dt: 0.005, output_every: 4}
