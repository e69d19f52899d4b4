# Stale shared memory (tests/tool/check_system_shm.sh): with a shared-memory participant
# profile (cdhd-launch --profile cdhd.participant.loopback.shm) the environment is killed
# with SIGKILL in contact and started again: its segments in /dev/shm stay behind (a killed
# process cannot remove them); the restarted node makes new ones, is not blocked, and is
# back at full weight. `fastdds shm clean` removes the left ones.
duration_s: 14
envelopes: []
faults:
  - {node: env, action: kill, at_s: 5.0, down_s: 1.0}
budgets:
  # This loaded 2-core VM's RT throttling (dmesg "sched: RT throttling activated": the
  # SCHED_FIFO processes used 95 % of a CPU) stalls the master's loop for ~100 ms now and
  # then; its reaction (a drop to pretension, every source faded in again) is checked like
  # a freeze of the master's, and the faults in its window on their rise.
  max_unplanned_stalls: 2
