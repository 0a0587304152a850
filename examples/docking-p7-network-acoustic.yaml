# Network file for docking over an acoustic-class link (issue 18, item 2; decision 018): 1 s one-way latency,
# 20 % loss and 10 kbit/s in both directions of the v1-v2 link of examples/docking-p7.yaml. The messages are
# sent compact (poses at every 5th stage, 1 mm / 1 mrad quanta: 968 bit each), at most every 0.2 s and only
# when the prediction moved by more than 1 mm (a heartbeat every 1 s); the receiver shifts a neighbour's
# plan forward to its own sample, steps the multipliers once per received message and damps the step by
# 0.3 s / age. Run in process (the API's murkit.docking.link_transport.LinkTransport) with
# controller.rounds=1 and controller.weights.R=[0.01, 0.01, 0.01]: it docks at about t = 28 s under
# 4.8 kbit/s per direction (tests/docking/test_acoustic_links.py).
murkit: 1
description: acoustic-class v1-v2 link (1 s, 20 % loss, 10 kbit/s) with compact, event-triggered messages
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
  update_on: new_data
defaults:
  latency_s: 1.0
  loss: 0.2
  bandwidth_bps: 10000
  queue_limit: 2
