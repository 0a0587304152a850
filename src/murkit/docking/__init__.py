"""Rendezvous and docking of vehicles by distributed MPC (spec 05): the docking application.

It stands above the simulator (its plants step :class:`murkit.sim.Simulation`) and uses the generic optimal
control of :mod:`murkit.control`.

Modules
-------
setup
    Validated description of a docking problem (vehicles, cameras, objects, links, tuning, capture).
cones
    Camera line-of-sight cones (half-plane normals, bearings).
model
    Symbolic pieces shared by the docking controllers (planar prediction model, dock points, cone rows).
dmpc
    The per-vehicle docking agent: multiplier state and updates (sub-gradient or Nesterov); its messages.
local_solvers, opti_faithful
    The agents' local problems and their solvers (stage-wise IPOPT / fatrop / real-time-iteration SQP, and
    the source-faithful Opti configuration).
target
    Target morphologies: the consensus slots (ports) and edges (port pairs) of each vehicle.
clearance
    Hull clearance between vehicles, negotiated like the coupled cones; the initial-pose check.
weld
    Welded planar vehicles moving as one rigid body (composite mass, damping and thrust).
transport
    Message exchange between agents and the in-process coordinator of the negotiation rounds.
centralised
    The centralised docking MPC baseline (Laplacian cost, hard cones).
capture
    Docking detection.
plant, plant_bluerov
    Plants the docking run drives: planar by default, or 6-DOF BlueROVs with thruster allocation and their
    own depth/attitude hold.
run
    Stepping a docking scenario sample by sample, and its results.
results, figures
    The result folder of a docking run and its two figures.
agents
    The agents as separate OS processes over Zenoh, with per-link fault injection.
"""
