"""Control: discretisation, MPC, graphs, dual decomposition and the distributed docking controller (spec 05).

Modules
-------
discretisation
    Explicit Euler and Butcher-tableau Runge–Kutta steps (both backends).
mpc
    Stage-wise optimal control problems on CasADi and a receding-horizon controller with warm starts.
graph
    Communication graphs: neighbour sets, oriented edges, incidence matrix, Laplacian.
dual_decomposition
    Consensus by dual decomposition with sub-gradient multiplier updates.
cones
    Camera line-of-sight cones (half-plane normals, bearings).
docking_setup
    Validated description of a docking problem (vehicles, cameras, objects, links, tuning, capture).
docking_model
    Symbolic pieces shared by the docking controllers (planar prediction model, dock points, cone rows).
docking_dmpc
    The per-vehicle docking agent: multiplier state and updates (sub-gradient or Nesterov); its messages.
local_solvers
    The agents' local problems and their solvers (stage-wise IPOPT / fatrop / real-time-iteration SQP, and
    the source-faithful Opti configuration).
transport
    Message exchange between agents and the in-process coordinator of the negotiation rounds.
centralised
    The centralised docking MPC baseline (Laplacian cost, hard cones).
capture
    Docking detection.
plant, plant_bluerov
    Plants the docking run drives: planar by default, or 6-DOF BlueROVs with thruster allocation and their
    own depth/attitude hold.
docking_run
    Stepping a docking scenario sample by sample, and its results.
docking_results, docking_figures
    The result folder of a docking run and its two figures.
"""
