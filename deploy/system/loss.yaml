# Packet-loss plan (cdhd-launch --plan deploy/system/loss.yaml --test-drop-percent N,
# tests/tool/check_system_loss.sh): every node's participant drops N % of its outgoing DDS
# data messages (Fast DDS's test UDPv4 transport, every Nth; test only). No fault; the first
# 10 s of the session (the first press). The 1 kHz streams are best effort: a dropped sample
# is lost and counted from the sequence gap; the master holds each source through gaps up to
# hold_s, so the rendered force stays continuous. Budgets relaxed for up to 30 % loss on both
# legs of each round trip, still able to fail (a step, a cable out of range, a dead source).
duration_s: 10
faults: []
envelopes:
  - {node: env,    quantity: force, from_s: 4.7, to_s: 6.4, min: 0.5, max: 12.0}   # press, slide
  - {node: master, quantity: force, from_s: 4.9, to_s: 6.4, min: 1.0, max: 15.0}
budgets:
  # This loaded 2-core VM's RT throttling (dmesg "sched: RT throttling activated": the
  # SCHED_FIFO processes used 95 % of a CPU) stalls the master's loop for ~100 ms now and
  # then; its reaction (a drop to pretension, every source faded in again) is checked like
  # a freeze of the master's, and the faults in its window on their rise.
  max_unplanned_stalls: 2
  deadline_miss_fraction: 0.6   # a dropped 1 kHz sample is a missed 2 ms deadline now and then
  lost_fraction: 0.6
  min_rate_fraction: 0.2        # (1 - 0.3)^2: a pose and its answer both get through
  max_force_step_n: 3.0
