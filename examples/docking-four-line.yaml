# Four planar vehicles assemble a line v1-v2-v3-v4 from scattered starts (issue 18): each docks its back port
# to the front port of the next; every vehicle but the first keeps the one ahead in its front camera, and
# the hulls (circles of 0.23 m) of vehicles that are not a pair keep 0.1 m apart. Links are left out, so every
# two vehicles are linked (the clearance and the cones are negotiated over the links).
#   murkit dock examples/docking-four-line.yaml --out results/four-line
# Docks (every pair captured and welded) at t = 20.65 s (measured); about 2.5 min wall on a shared
# 2-core machine.
murkit: 1
name: docking-four-line
description: Four vehicles assemble a line from scattered starts (issue 18).

vehicles:
  v1:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [4.0, 0.8], yaw_deg: 0}
    ports:
      front: {position: [0.23, 0], facing_deg: 0}
      back: {position: [-0.23, 0], facing_deg: 180}
    hull_radius: 0.23
  v2:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [2.0, -0.6], yaw_deg: 10}
    ports:
      front: {position: [0.23, 0], facing_deg: 0}
      back: {position: [-0.23, 0], facing_deg: 180}
    hull_radius: 0.23
    cameras:
      front: {mounting_angle_deg: 0, half_angle_deg: 40, target: v1}
  v3:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [0.0, 0.7], yaw_deg: -10}
    ports:
      front: {position: [0.23, 0], facing_deg: 0}
      back: {position: [-0.23, 0], facing_deg: 180}
    hull_radius: 0.23
    cameras:
      front: {mounting_angle_deg: 0, half_angle_deg: 40, target: v2}
  v4:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [-2.0, -0.5], yaw_deg: 10}
    ports:
      front: {position: [0.23, 0], facing_deg: 0}
      back: {position: [-0.23, 0], facing_deg: 180}
    hull_radius: 0.23
    cameras:
      front: {mounting_angle_deg: 0, half_angle_deg: 40, target: v3}

target:
  pairs:
    - [v1.back, v2.front]
    - [v2.back, v3.front]
    - [v3.back, v4.front]
  capture: {position_tol: 0.05, heading_tol_deg: 5, speed_tol: 0.05}
  weld: true          # a captured pair moves on as one rigid body

controller:
  dt: 0.05            # s
  horizon: 30
  rounds: 5
  kappa: 30
  gamma: 2
  weights: {P: [15, 15, 15], W: [10, 10, 10], R: [0.01, 0.01, 0.01]}
  cone_margin_deg: 5  # the cones are held through multipliers: a margin inside the 40 deg field of view
  clearance: 0.1      # m between the hulls of two vehicles that are not a pair

simulation:
  samples: 1800       # 90 s at most
  stop_at_capture: true
