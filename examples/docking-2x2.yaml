# Four planar vehicles assemble a 2x2 block from scattered starts (issue 18). Square vehicles (0.4 m, a
# circular hull of 0.2 m) with a port on each side; final layout, North up:
#     v1 v2        v1.starboard - v2.port, v3.starboard - v4.port,
#     v3 v4        v1.back - v3.front,     v2.back - v4.front      (a cycle of four pairs)
# The diagonal vehicles are not pairs: their hulls keep 0.05 m apart (0.166 m in the block). The rear
# vehicles watch the front ones, the right-hand ones their left-hand neighbour.
#   murkit dock examples/docking-2x2.yaml --out results/2x2
# Docks (all four pairs captured and welded) at t = 9.8 s (measured); about 1 min wall on a shared 2-core machine.
murkit: 1
name: docking-2x2
description: Four vehicles assemble a 2x2 block from scattered starts (issue 18).

vehicles:
  v1:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [2.0, -1.5], yaw_deg: 0}
    ports:
      front: {position: [0.2, 0], facing_deg: 0}
      back: {position: [-0.2, 0], facing_deg: 180}
      starboard: {position: [0, 0.2], facing_deg: 90}
      port: {position: [0, -0.2], facing_deg: -90}
    hull_radius: 0.2
  v2:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [2.2, 1.5], yaw_deg: 0}
    ports:
      front: {position: [0.2, 0], facing_deg: 0}
      back: {position: [-0.2, 0], facing_deg: 180}
      starboard: {position: [0, 0.2], facing_deg: 90}
      port: {position: [0, -0.2], facing_deg: -90}
    hull_radius: 0.2
    cameras:
      port: {mounting_angle_deg: -90, half_angle_deg: 40, target: v1}
  v3:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [-1.0, -1.2], yaw_deg: 0}
    ports:
      front: {position: [0.2, 0], facing_deg: 0}
      back: {position: [-0.2, 0], facing_deg: 180}
      starboard: {position: [0, 0.2], facing_deg: 90}
      port: {position: [0, -0.2], facing_deg: -90}
    hull_radius: 0.2
    cameras:
      front: {mounting_angle_deg: 0, half_angle_deg: 40, target: v1}
  v4:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [-0.8, 1.6], yaw_deg: 0}
    ports:
      front: {position: [0.2, 0], facing_deg: 0}
      back: {position: [-0.2, 0], facing_deg: 180}
      starboard: {position: [0, 0.2], facing_deg: 90}
      port: {position: [0, -0.2], facing_deg: -90}
    hull_radius: 0.2
    cameras:
      front: {mounting_angle_deg: 0, half_angle_deg: 40, target: v2}
      port: {mounting_angle_deg: -90, half_angle_deg: 40, target: v3}

target:
  pairs:
    - [v1.starboard, v2.port]
    - [v3.starboard, v4.port]
    - [v1.back, v3.front]
    - [v2.back, v4.front]
  capture: {position_tol: 0.05, heading_tol_deg: 5, speed_tol: 0.05}
  weld: true

controller:
  dt: 0.05            # s
  horizon: 30
  rounds: 5
  kappa: 30
  gamma: 2
  weights: {P: [15, 15, 15], W: [10, 10, 10], R: [0.01, 0.01, 0.01]}
  cone_margin_deg: 5  # the cones are held through multipliers: a margin inside the 40 deg field of view
  clearance: 0.05      # m between the hulls of two vehicles that are not a pair

simulation:
  samples: 1800       # 90 s at most
  stop_at_capture: true
