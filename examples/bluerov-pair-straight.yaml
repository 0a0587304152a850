# Two BlueROVs (preset bluerov-tank) joined side by side by the aluminium bracket (preset bluerov-bracket,
# table P5), modelled as a module of its own between them. Straight run (spec 04): 3 s at rest, then every surge thruster of both vehicles at a 200 us offset.
# Thruster order t1..t6 as in the preset: t1, t2 front (axes +-45 deg forward), t3, t4 rear (axes pointing
# backwards, spec 07 X row), t5, t6 vertical. Forward surge therefore commands 1500 + d on t1, t2 and
# 1500 - d on t3, t4 (the vehicle's own mixer does this when the source says "1500 + d on all").
murkit: 1
name: bluerov-pair-straight
modules:
  port_rov: {preset: bluerov-tank, position: [0, 0, 0]}
  bracket: {preset: bluerov-bracket, position: [0, 0.391, 0]}
  starboard_rov: {preset: bluerov-tank, position: [0, 0.782, 0]}
connections:
  - {between: [port_rov, bracket], ports: [starboard, port]}
  - {between: [bracket, starboard_rov], ports: [starboard, port]}
inputs:
  port_rov:
    pwm:
      table:
      - [0, 1500, 1500, 1500, 1500, 1500, 1500]
      - [3.0, 1700, 1700, 1300, 1300, 1500, 1500]
  starboard_rov:
    pwm:
      table:
      - [0, 1500, 1500, 1500, 1500, 1500, 1500]
      - [3.0, 1700, 1700, 1300, 1300, 1500, 1500]
simulation: {duration: 12.0, dt: 0.005, output_every: 4}
