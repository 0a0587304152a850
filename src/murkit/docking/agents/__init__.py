"""Docking agents as separate OS processes over Zenoh, with per-link fault injection (issue 8, items 1-3).

Modules
-------
network
    The network file: link faults, timeouts, message encoding, injected agent faults (strict schema).
link_faults
    The simulated round clock and the per-link emulator (latency, jitter, loss, reordering, bandwidth).
wire
    Compact, versioned wire formats (negotiation messages, states, control, JSON reports).
zenoh_transport
    Zenoh sessions: peer mesh on loopback or clients of a router; key layout.
hold
    The position hold of a vehicle that lost a neighbour.
processes
    Process groups, orderly stop, parent-death signal, ``atexit`` clean-up: no orphans.
agent_process
    The per-vehicle process (``python -m murkit.docking.agents.agent_process``).
coordinator
    :class:`~murkit.docking.agents.coordinator.ProcessDockingController`, a docking controller whose agents are
    processes; the plant stays with :class:`murkit.docking.run.DockingRun`.
results
    What a multi-process run adds to the result folder (``network.csv``, ``summary.json["distributed"]``).
"""
