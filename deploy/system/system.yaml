# The whole system for cdhd-launch (docs/system.md): which nodes run, with which arguments,
# the names, the DDS domain and profile, the source that stops and comes back, the force
# envelopes during contact and the budgets every stream must meet (exit 0 only then).
#
# Placeholders in args / status: ${device} ${robot} ${env} ${mapper} (names below),
# ${profile} ${domain} (dds below), ${system_dir} (this file's folder), ${deploy_dir}.
# cdhd-launch adds --summary-file <report-dir>/<node>.json to every node.
# Times are seconds since the master's start (its scripted operator session starts with it).

names:
  device: cdhd          # <device>/measured_cp, servo_cf, status
  robot: psm1           # <robot>/servo_cp, measured_cp, measured_cf, status
  env: env              # <env>/contacts, status
  mapper: mapper        # <mapper>/status

dds:
  profile: cdhd.participant.loopback.udp   # loopback UDP only: no shared memory
  domain: 42

duration_s: 24
stop_timeout_s: 10

# A source that stops and comes back: SIGTERM at at_s, started again down_s later. Its
# deadline budget is not charged from the stop until grace_s after it is back at full weight.
restart:
  node: echo
  at_s: 6
  down_s: 1.0
  grace_s: 1.0

# Start order: as listed, the master last. Stop order: the master first, then the others in
# reverse. cpus: taskset -c list (the master pins its own loop thread to CPU 1, master.yaml).
nodes:
  - name: echo
    kind: source
    source_id: 1
    path: "pose -> echo -> master"
    executable: cdhd-echo
    summary_file: false   # the echo writes no summary: the master's covers its path
    cpus: "0"
    args: >-
      --profile ${profile} --domain ${domain} --light-qos --device ${device} --source-id 1
      --stiffness 20 --max-force 2

  - name: master
    kind: master
    executable: cdhd-master
    args: >-
      --config ${system_dir}/master.yaml --profile ${profile} --domain ${domain}
      --device-name ${device} --stream-qos light --enable

# Force ranges (N) in script time: "master" is the rendered force (DeviceStatus), a node's
# name its commanded force (NodeStatus).
envelopes: []

# Budgets for a loopback run on a loaded 2-core VM: generous, but each can fail.
budgets:
  deadline_miss_fraction: 0.2   # missed 2 ms deadlines / (samples + misses), per stream
  lost_fraction: 0.05           # samples lost on the wire / received, per stream
  rtt_p99_us: 50000             # pose -> source -> master round trip p99, per source
  max_force_step_n: 0.5         # rendered force change between two cycles (a fade is smooth)
  tension_tolerance_n: 1.0e-6   # every cable in [t_min - tol, t_max + tol]
  min_rate_fraction: 0.3        # each source's answers used in at least this share of cycles

check_shm: true
