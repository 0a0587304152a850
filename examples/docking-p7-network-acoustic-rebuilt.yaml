# Network file for docking over an acoustic-class link (issue 18, item 2; decision 018): 1 s one-way latency,
# 20 % loss and 10 kbit/s in both directions of the v1-v2 link of examples/docking-p7.yaml. The messages are
# sent compact (poses at every 5th stage, 1 mm / 1 mrad quanta: 968 bit each), at most every 0.2 s and only
# when the prediction moved by more than 1 mm (a heartbeat every 1 s). The receiver shifts a neighbour's
# plan forward to its own sample, rebuilds the neighbour's consensus pose from that predicted pose and its
# own copy of the multipliers (neighbour_consensus: rebuilt: the old message's multiplier never enters the
# step), steps the multipliers every round and damps the step by 0.3 s / age. Run in process with
#   murkit dock examples/docking-p7.yaml --network examples/docking-p7-network-acoustic-rebuilt.yaml \
#     --set "controller.weights.R=[0.01, 0.01, 0.01]" --set controller.rounds=1 --samples 1200
# it docks at 21.25-22.45 s for each of the loss seeds 1-10 (ideal link: 20.6 s) under 4.7 kbit/s per direction
# (docs/reproduce.md, benchmarks/acoustic_seeds.py; tests/docking/test_acoustic_links.py). The first-pass
# configuration, without the rebuilt consensus, is examples/docking-p7-network-acoustic.yaml.
murkit: 1
description: acoustic-class v1-v2 link (1 s, 20 % loss, 10 kbit/s), compact event-triggered messages, rebuilt consensus
seed: 3
message:
  encoding: compact
  stride: 5
  quantum_m: 1e-3
  quantum_rad: 1e-3
  send_threshold_m: 1e-3
  min_interval_s: 0.2
  max_interval_s: 1.0
  stale_fresh_s: 0.3
  update_on: every_round
  neighbour_consensus: rebuilt
defaults:
  latency_s: 1.0
  loss: 0.2
  bandwidth_bps: 10000
  queue_limit: 2
