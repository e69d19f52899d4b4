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

duration_s: 20.5        # the session (master.yaml's script) from the master's first status
stop_timeout_s: 10
startup_timeout_s: 30   # until the master's first status

# Planned faults (docs/system.md, "Faults"): action term (SIGTERM) or kill (SIGKILL), the
# node started again down_s later (restart: false leaves it down), or stop (SIGSTOP, SIGCONT
# down_s later; the master too), or process (a command of the plan's own run from at_s for
# for_s, then SIGTERM). Here a source that stops and comes back: SIGTERM at 15 s (in contact:
# the second press), started again 1 s later. The node's streams (every stream for
# the master or a node without a source) are not charged from the fault until grace_s after
# the system is back at full weight. deploy/system/faults_*.yaml are further plans
# (cdhd-launch --plan FILE); the older key `restart: {node, at_s, down_s, grace_s}` is one
# term fault.
faults:
  - {node: env, action: term, at_s: 15.0, down_s: 1.0, grace_s: 1.0}

# Start order: as listed, the master last; stop order: the master first, then the others in
# reverse. Every node but the master switches off with enabled: false (or --disable NAME).
# cpus: taskset -c list (the master pins its own loop thread to CPU 1 and keeps its other
# threads off it, master.yaml; its DDS threads run SCHED_FIFO 40 there: realtime.dds_priority).
# fifo_priority: the whole process runs SCHED_FIFO (every thread, Fast DDS's too), so that
# normal work on the machine (a build) cannot starve the streams; cdhd-launch --no-fifo, or a
# refusal, falls back to the node's own settings: normal scheduling for the remote nodes
# (mapper.yaml and robot.yaml ask for no SCHED_FIFO, loop or DDS; the environment and the
# echo get no --priority / --dds-priority here), the master's loop 80 and DDS 40.
# kind: master | source (a servo_cf source_id of master.yaml) | node; status: the prefix of
# its NodeStatus (<prefix>/status), read for the per-second line and the budgets.
nodes:
  - name: robot
    kind: node
    status: ${robot}
    executable: cdhd-robot-sim
    fifo_priority: 20
    args: >-
      --config ${system_dir}/robot.yaml --robot ${robot}
      --profile ${profile} --domain ${domain} --stream-qos light

  - name: mapper
    kind: source
    source_id: 2
    status: ${mapper}
    path: "pose -> mapper -> robot -> mapper -> master"
    # The master measures pose -> mapper -> master (the mapper echoes the newest pose); the
    # robot's hops come from the summaries: servo_cp's age at the robot, the robot sample's
    # age at the mapper.
    path_adds: "robot:servo_cp_age_us mapper:robot_sample_age_us"
    executable: cdhd-mapper
    fifo_priority: 20
    args: >-
      --config ${system_dir}/mapper.yaml --device-name ${device} --robot ${robot} --name ${mapper}
      --source-id 2 --profile ${profile} --domain ${domain} --stream-qos light

  - name: env
    kind: source
    source_id: 3
    status: ${env}
    path: "pose -> virtual env -> master"
    executable: cdhd-virtual-env
    fifo_priority: 20
    args: >-
      --scene ${system_dir}/scene.yaml --device-name ${device} --name ${env} --source-id 3
      --profile ${profile} --domain ${domain} --stream-qos light

  - name: echo          # the test spring (optional): its round trip beside the others'
    kind: source
    source_id: 1
    path: "pose -> echo -> master"
    executable: cdhd-echo
    summary_file: false   # the echo writes no summary: the master's covers its path
    fifo_priority: 20
    args: >-
      --device-name ${device} --source-id 1 --anchor 0 -0.040 -0.010 --stiffness 10 --max-force 1
      --profile ${profile} --domain ${domain} --stream-qos light

  - name: master
    kind: master
    executable: cdhd-master
    fifo_priority: 20   # every thread above normal work; its DDS side 40 and its loop 80 (master.yaml)
    args: >-
      --config ${system_dir}/master.yaml --device-name ${device} --enable
      --profile ${profile} --domain ${domain} --stream-qos light

# Force (|F|, N) and grasp moment (|τρ|, N·m) ranges in session time: "master" is what it
# rendered (<dev>/status), a node's name what that node commanded (its NodeStatus). The
# windows leave the start of each contact out (the robot follows with 8 Hz bandwidth).
envelopes:
  - {node: env,    quantity: force, from_s: 1.0,  to_s: 2.8,  min: 0.0,   max: 0.1}   # free
  - {node: env,    quantity: force, from_s: 4.7,  to_s: 6.4,  min: 0.5,   max: 12.0}   # press, slide
  - {node: mapper, quantity: force, from_s: 4.9,  to_s: 6.4,  min: 0.3,   max: 5.0}
  - {node: master, quantity: force, from_s: 4.9,  to_s: 6.4,  min: 1.0,   max: 15.0}
  - {node: env,    quantity: grasp, from_s: 8.7,  to_s: 9.4,  min: 0.005, max: 0.6}   # pinch
  - {node: mapper, quantity: grasp, from_s: 8.9,  to_s: 9.4,  min: 0.002, max: 0.1}
  - {node: env,    quantity: force, from_s: 13.8, to_s: 14.9, min: 0.5,   max: 12.0}   # press again

# Budgets for a loopback run on a loaded 2-core VM (five processes with 1 kHz loops and their
# DDS threads on two cores): generous, but each can fail (tests/tool/check_system.sh).
budgets:
  deadline_miss_fraction: 0.3   # missed 2 ms deadlines / (samples + misses), per stream
  lost_fraction: 0.5            # sequence gaps / (samples + gaps), per stream: lost on the wire
                                # or superseded in a starved writer's hand-off (never sent)
  rtt_p99_us: 50000             # pose -> source -> master round trip p99, per source (= the
                                # master's max_pose_age_s: older answers are rejected anyway)
  composed_rtt_p99_us: 150000   # pose -> mapper -> robot -> mapper -> master, sum of the hops' p99
  max_force_step_n: 3.0         # rendered force change between two cycles, whole run (contact
                                # onset at speed through late answers; a source returning at
                                # full force would step by all of its force)
  outage_step_fraction: 0.5     # faults: largest change per status period (10 ms) over the
                                # fault / the source's force before it (fade: ~0.2) ...
  fault_step_floor_n: 3.0       # ... + this: the other sources' own changes meanwhile (the
                                # environment's stick-slip on the tray in the slow slide: up
                                # to 2.2 N per 10 ms by itself); a resumption at full force of
                                # a small source is caught by the fade-in check instead
  tension_tolerance_n: 1.0e-6   # every cable in [t_min - tol, t_max + tol]
  min_rate_fraction: 0.3        # each source's answers used in at least this share of cycles

check_shm: true
