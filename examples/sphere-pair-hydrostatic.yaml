# Hydrostatic free decay of two spherical hulls (preset sphere-hull, table P3) joined by a 0.596 m metal rod;
# hull B is mounted rolled 90 deg about its x-axis relative to hull A (spec 06, P3). The rod (0.5 kg) is not
# modelled as a body here; its midpoint is the common point.
murkit: 1
name: sphere-pair-hydrostatic
modules:
  A: {preset: sphere-hull, position: [0, 0, 0]}
  B: {preset: sphere-hull, position: [0, 0.596, 0], euler_deg: [90, 0, 0]}
connections:
  - {between: [A, B], point_A: [0, 0.298, 0], point_B: [0, 0, 0.298]}
simulation: {duration: 20.0, dt: 0.005, output_every: 4}
