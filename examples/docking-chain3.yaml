# Three planar vehicles assemble a chain v1-v2-v3, each docking its back port to the front port of the one
# behind (issue 18): one consensus edge per port pair, on the pose of the two ports.
#   murkit dock examples/docking-chain3.yaml --out results/chain3
# Docks (both pairs captured and welded) at t = 12.5 s (measured); about 1 min wall on a shared 2-core machine.
murkit: 1
name: docking-chain3
description: Three vehicles into a chain with distinct ports (issue 18).

vehicles:
  v1:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [2.0, 0.5], yaw_deg: 10}
    ports:
      front: {position: [0.23, 0], facing_deg: 0}      # body frame x, y (m); facing from x to starboard
      back: {position: [-0.23, 0], facing_deg: 180}
    hull_radius: 0.23
  v2:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [0.0, -1.0], yaw_deg: -15}
    ports:
      front: {position: [0.23, 0], facing_deg: 0}
      back: {position: [-0.23, 0], facing_deg: 180}
    hull_radius: 0.23
  v3:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [-2.0, 0.8], yaw_deg: 5}
    ports:
      front: {position: [0.23, 0], facing_deg: 0}
      back: {position: [-0.23, 0], facing_deg: 180}
    hull_radius: 0.23

target:
  pairs:
    - [v1.back, v2.front]
    - [v2.back, v3.front]
  capture: {position_tol: 0.05, heading_tol_deg: 5, speed_tol: 0.05}

controller:
  dt: 0.05
  horizon: 30
  rounds: 5
  kappa: 30
  gamma: 2
  weights: {P: [15, 15, 15], W: [10, 10, 10], R: [0.01, 0.01, 0.01]}
  clearance: 0.1          # m between the hulls of vehicles that are not a pair

simulation:
  samples: 600            # 30 s
  stop_at_capture: true
