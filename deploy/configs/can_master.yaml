# cdhd-master on CAN drives: eight CiA 402 drives behind the `can` backend (docs/can.md).
#   cdhd-drive-sim --config deploy/configs/can_master.yaml --listen 127.0.0.1:47000 &
#   cdhd-master --config deploy/configs/can_master.yaml --device can:udp://127.0.0.1:47000
# On hardware: --device can:socketcan:can0 (needs AF_CAN: modprobe can can_raw).
# Keys, ranges and units: `cdhd-master --help`, docs/can.md.
realtime:
  priority: 0                 # SCHED_FIFO priority (0: normal scheduling; 80 on the real rig)
  lock_memory: false
  cpu: -1
  isolate_cpu: false
  spin_us: 100

device:
  backend: can:udp://127.0.0.1:47000   # can:socketcan:can0 on the real bus
  geometry: default.yaml
  can:
    master_node_id: 100       # our heartbeat's node id
    period_s: 0.001           # SYNC every cycle
    sync_window_s: 0.0004     # wait at most 400 µs after SYNC for the eight TPDOs
    tpdo_gap_window_s: 0.025  # TPDOs missing up to 25 ms: hold t_min, then fade in; longer: FAULT
    sdo_timeout_s: 0.05
    boot_timeout_s: 3.0
    master_heartbeat_s: 0.01  # we send a heartbeat every 10 ms ...
    drive_consumer_timeout_s: 0.1  # ... the drives react when it is missing for 100 ms
    drive_heartbeat_s: 0.05   # the drives' heartbeat period
    drive_heartbeat_timeout_s: 0.25
    fault_reaction: quick_stop_hold  # quick stop, hold t_min for fault_hold_s, power off
    fault_hold_s: 0.5
    encoder_jump_mm: 5.0
    cables:                   # node id and scaling per cable 1..8
      - {node_id: 1, drum_radius_mm: 16, counts_per_rev: 4096, gear_ratio: 1, efficiency: 1, zero_offset_counts: 963, max_torque_mnm: 2000}
      - {node_id: 2, drum_radius_mm: 16, counts_per_rev: 4096, gear_ratio: 1, efficiency: 1, zero_offset_counts: 1963, max_torque_mnm: 2000}
      - {node_id: 3, drum_radius_mm: 16, counts_per_rev: 4096, gear_ratio: 1, efficiency: 1, zero_offset_counts: 2963, max_torque_mnm: 2000}
      - {node_id: 4, drum_radius_mm: 16, counts_per_rev: 4096, gear_ratio: 1, efficiency: 1, zero_offset_counts: 3963, max_torque_mnm: 2000}
      - {node_id: 5, drum_radius_mm: 16, counts_per_rev: 4096, gear_ratio: 1, efficiency: 1, zero_offset_counts: 4963, max_torque_mnm: 2000}
      - {node_id: 6, drum_radius_mm: 16, counts_per_rev: 4096, gear_ratio: 1, efficiency: 1, zero_offset_counts: 5963, max_torque_mnm: 2000}
      - {node_id: 7, drum_radius_mm: 16, counts_per_rev: 4096, gear_ratio: 1, efficiency: 1, zero_offset_counts: 6963, max_torque_mnm: 2000}
      - {node_id: 8, drum_radius_mm: 16, counts_per_rev: 4096, gear_ratio: 1, efficiency: 1, zero_offset_counts: 7963, max_torque_mnm: 2000}
    homing:
      required: false         # true on the rig: home in the docking pose, offsets persisted
      offsets_file: ""        # e.g. /var/lib/cdhd/can_offsets.txt
      samples: 20
      max_spread_mm: 0.05
      max_residual_mm: 0.05
    bus_log: ""               # a candump -l file ("" : none)
    bus_log_enabled: true     # its initial switch; SIGUSR1 to cdhd-master toggles it
