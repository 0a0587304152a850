"""Generic optimal control: discretisation, MPC, communication graphs, dual decomposition (spec 05).

Nothing here knows about docking or the simulator; the docking application is :mod:`murkit.docking`, the
assembly controller :mod:`murkit.assembly`.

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
"""
