"""Docking agents as separate OS processes over Zenoh: fault injection, authenticated and checked messages.

Issue 8, items 1-3 (processes, link faults, lifecycle) and issue 15, item 9 (decision 009: no stranger steers).

Modules
-------
network
    The network file: link faults, timeouts, message encoding, injected agent faults (strict schema).
link_faults
    The simulated round clock and the per-link emulator (latency, jitter, loss, reordering, bandwidth).
wire
    Compact, versioned wire formats (negotiation messages, states, control, JSON reports).
auth
    The per-run secret and the HMAC-SHA256 seal of every message (sender, sequence number, replay refusal).
zenoh_transport
    Zenoh sessions: peer mesh on loopback (user-password authenticated) or clients of a router; key layout.
hold
    The position hold of a vehicle that lost a neighbour.
processes
    Process groups, orderly stop, parent-death signal, ``atexit`` clean-up: no orphans.
agent_process
    The per-vehicle process (``python -m murkit.docking.agents.agent_process``).
coordinator
    :class:`~murkit.docking.agents.coordinator.ProcessDockingController`, a docking controller whose agents are
    processes; the plant stays with :class:`murkit.docking.run.DockingRun`.
reports
    The coordinator's checks of the agents' reports (schema, ``u_max``, sizes) and the control output from them.
results
    What a multi-process run adds to the result folder (``network.csv``, ``summary.json["distributed"]``).
"""
