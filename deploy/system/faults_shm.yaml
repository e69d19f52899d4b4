# Stale shared memory (tests/tool/check_system_shm.sh): with a shared-memory participant
# profile (cdhd-launch --profile cdhd.participant.loopback.shm) the environment is killed
# with SIGKILL in contact and started again: its segments in /dev/shm stay behind (a killed
# process cannot remove them); the restarted node makes new ones, is not blocked, and is
# back at full weight. `fastdds shm clean` removes the left ones.
duration_s: 10
envelopes: []
faults:
  - {node: env, action: kill, at_s: 5.0, down_s: 1.0}
