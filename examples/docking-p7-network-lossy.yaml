# Network file for a multi-process docking run (format: murkit.docking.agents.network): the v1-v2 link of
# examples/docking-p7.yaml with 100 ms one-way latency and 10 % message loss in both directions. Faults act on
# the simulated round clock (round period dt / rounds = 3.3 ms), so 100 ms delays every message by 30 rounds,
# i.e. two samples; a round without a fresh message uses the neighbour's last delivered one, shifted.
#   murkit dock examples/docking-p7.yaml --agents processes --network examples/docking-p7-network-lossy.yaml
murkit: 1
description: 100 ms latency and 10 % loss on the v1-v2 link
seed: 7
links:
  - {between: [v1, v2], latency_s: 0.1, loss: 0.1}
