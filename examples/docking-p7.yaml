# Rendezvous and docking of two planar vehicles under the distributed MPC (spec 05; Table P7 of spec 06).
# v1 inspects the fixed object O_A (keeps it in its front camera and stays within 3 m of it) while it
# rendezvous with v2; v1's port camera watches v2 and v2's starboard camera watches v1.
#
# What each run shows, and how long it takes (800 samples = 40 s simulated; real-time configuration below):
#   murkit dock examples/docking-p7.yaml --out results/p7
#     Table P7 as given (R = 10): the vehicles creep, 5.83 m -> 5.40 m in 40 s, and do NOT dock. The input
#     weight, not a bug: over the 1.5 s horizon the receding-horizon gain is 0.06 N/m, a 513 s time constant
#     (docs/theory/docking.md, "Why Table P7's R = 10 does not dock"). About 16 s on one core of a shared
#     2-core machine at load 2 (measured, 13 s CPU); longer on a busy machine.
#   murkit dock examples/docking-p7.yaml --out results/p7-docks --set "controller.weights.R=[0.01, 0.01, 0.01]"
#     The behaviour the source describes: full thrust, cones and d_max active, docked at about t = 21 s.
#   Add the source's own solver configuration (below) to reproduce its timing: about 1.1 s per sample, so
#   about 15 min for the 800 samples.
murkit: 1
name: docking-p7
description: Table P7 of spec 06, the source's docking scenario.

vehicles:
  v1:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}   # kg, kg/s, N (N m for yaw)
    initial: {position: [4, 3], yaw: -0.2, velocity: [0, 0, 0]}           # N, E (m); rad; u, v (m/s), r (rad/s)
    cameras:
      front: {mounting_angle_deg: 0, half_angle_deg: 25, target: O_A}      # purely local cone
      port: {mounting_angle_deg: -90, half_angle_deg: 25, target: v2}      # negotiated cone
    distance_limits:
      - {object: O_A, d_max: 3.0}                                          # m
    size: [0.46, 0.34, 0.25]                                               # m, for reports (BlueROV-like)
  v2:
    model: {M_diag: [10, 10, 1], D_diag: [30, 30, 1], u_max: [5, 5, 1.5]}
    initial: {position: [1, -2], yaw: -0.58, velocity: [0, 0, 0]}
    cameras:
      starboard: {mounting_angle_deg: 90, half_angle_deg: 25, target: v1}
    size: [0.46, 0.34, 0.25]

objects:
  O_A: [6.1, 3.0]                                                          # N, E (m)

links:
  - [v1, v2]

controller:
  dt: 0.05            # s
  horizon: 30         # N
  rounds: 15          # L negotiation rounds per sample
  kappa: 30           # LOS multiplier step
  gamma: 2            # consensus multiplier step
  # Table P7's weights. With R = 10 the input cost outweighs what the 1.5 s horizon gains from moving: the
  # vehicles close only about 0.4 m in 40 s (not docked; no reading of the cost docks in 40 s, not even an
  # input normalised by u_max or an infinite horizon). R = 0.01 (or below about 0.1) docks, at about t = 21 s.
  weights: {P: [15, 15, 15], W: [10, 10, 10], R: [10, 10, 10]}
  discretisation: rk4
  cone_margin_deg: 0  # safety margin inside the field of view (the source used none)
  # The real-time configuration (the default): one SQP iteration per round on the closed-form local problem,
  # the final round converged (final_max_iter 4), Nesterov's multiplier updates, the rounds' QPs Gauss-Newton,
  # condensed, by DAQP (solver.round_qp), and the rounds stopped early once the negotiation has converged
  # (stop_gap 0.001, stop_step 0.3; rounds stays the cap). The source's own
  # configuration, for reproduction:
  #   --set controller.solver.name=ipopt-opti-faithful --set controller.consensus=states
  #   --set controller.multiplier_update=subgradient --set controller.stop_gap=
  # (IPOPT on the stage-wise problem, the former default: controller.solver.name=ipopt, with max_iter=200 and
  # multiplier_update=subgradient; murkit.scenario.docking.CONFIGURATIONS names all three.)
  solver: {name: sqp, expand: true, warm_start: true, max_iter: 1}
  multiplier_update: nesterov

capture:
  - {between: [v1, v2], position_tol: 0.05, heading_tol_deg: 5, speed_tol: 0.05}

simulation:
  samples: 800        # 40 s
  plant_substeps: 1
  stop_at_capture: false
