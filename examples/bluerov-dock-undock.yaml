# Dock then undock: two BlueROVs drift towards each other, are welded at t = 2 s (velocities projected onto the
# new connection: a perfectly inelastic, momentum-conserving capture), fly together under the port vehicle's
# thrust, and separate at t = 8 s.
murkit: 1
name: bluerov-dock-undock
modules:
  A: {preset: bluerov-tank, position: [0, 0, 0], velocity: [0, 0.1, 0, 0, 0, 0]}
  B: {preset: bluerov-tank, position: [0, 0.5, 0], velocity: [0, -0.1, 0, 0, 0, 0]}
events:
  - {at: 2.0, connect: [A, B]}
  - {at: 8.0, disconnect: [A, B]}
inputs:
  A:
    pwm:
      table:
      - [0, 1500, 1500, 1500, 1500, 1500, 1500]
      - [3.0, 1650, 1650, 1350, 1350, 1500, 1500]
simulation: {duration: 12.0, dt: 0.005, output_every: 4}
