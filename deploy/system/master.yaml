# cdhd-master configuration of the whole system (cdhd-launch, deploy/system/system.yaml): the
# simulated device runs a scripted operator session; three force sources (echo, mapper,
# virtual environment). Same keys as deploy/master/master.yaml.
# Units: SI unless the key says
# otherwise (mm, deg). Every key is optional; unknown keys, duplicate keys, an empty file and
# values outside the range given beside each key are errors (`cdhd-master --help` and
# docs/config.md list every key with its range, unit and default).
loop:
  rate_hz: 1000               # [100, 4000] Hz; 1000 default (--rate)
  status_rate_hz: 100         # [1, 4000] Hz, at most rate_hz: <dev>/status
  fault_hold_s: 2.0           # [0, 60] s: FAULT: hold t_min pretension this long, then motor power off
  max_cable_speed_mm_s: 2000  # [1, 10000] mm/s: a faster length change between two cycles is an encoder jump
  max_dpk_residual_mm: 0.5    # [0.001, 5] mm: a larger DPK least-squares residual is a DPK failure
  velocity_cutoff_hz: 50      # [1, 1000] Hz, at most rate_hz / 2: low-pass of the finite-difference twist
  pause_on_presence_lost: true
  dpk_max_iterations: 8       # [1, 50]: warm solve (2 iterations on a 1 kHz trajectory)
  cold_iterations_per_cycle: 6  # [1, 20]: cold start, Gauss-Newton iterations per cycle
  cold_max_cycles: 100        # [1, 10000]: cycles a cold start may take before it has failed
  stall_periods: 100          # [2, 100000]: a longer gap between cycles is a stall: sources fade in again
  wrench: whole-hand          # whole-hand (default) or paper (docs/model.md §3)

realtime:
  priority: 80                # [0, 99]: SCHED_FIFO priority of the loop thread (0: normal scheduling)
  dds_priority: 40            # [0, 98], below priority: SCHED_FIFO of every DDS thread (Fast DDS's, the publisher threads; 0: normal)
  lock_memory: true           # mlockall; a warning when not permitted
  cpu: 1                      # [-1, 1023]: pin the loop thread to this CPU (-1: no pinning)
  isolate_cpu: true           # and keep every other thread of the process (DDS) off it
  spin_us: 100                # [0, 500] µs: sleep until 100 µs before each period, then spin (0: sleep only)

device:
  backend: sim
  geometry: default.yaml
  sim:
    # The operator session (seconds since the master's first cycle; offsets from the
    # workspace centre: x y z mm, θx θy θz ρ deg; minimum-jerk between waypoints, so the hand
    # stops at each; buttons from each waypoint's time on). The virtual tray (scene.yaml) and
    # the robot's tissue (robot.yaml, through the mapper at scale 1) are 7.5 mm below the
    # centre: a 10 mm press goes 2.5 mm in. The sponge sits between the fingertips and the
    # robot's graspable object at the tool's start: closing ρ by 7 deg pinches both.
    motion: script
    presence: true
    encoder_resolution_mm: 0.001
    noise_mm: 0.0005
    seed: 1
    script:
      - {at_s: 0.0,  offset: [0, 0, 0, 0, 0, 0, 0]}       # the sources fade in
      - {at_s: 2.0,  offset: [0, 0, 0, 0, 0, 0, 0]}
      - {at_s: 3.5,  offset: [0, 0, -5, 0, 0, 0, 0]}      # approach
      - {at_s: 4.5,  offset: [0, 0, -10, 0, 0, 0, 0]}     # touch: 2.5 mm into the surface
      - {at_s: 6.5,  offset: [0, -15, -10, 0, 0, 0, 0]}   # slide with friction
      - {at_s: 7.5,  offset: [0, 0, 0, 0, 0, 0, 0]}       # lift off, back
      - {at_s: 8.5,  offset: [0, 0, 0, 0, 0, 0, -7]}      # pinch
      - {at_s: 9.5,  offset: [0, 0, 0, 0, 0, 0, -7]}
      - {at_s: 10.5, offset: [0, 0, 0, 0, 0, 0, 0]}       # release
      - {at_s: 11.0, offset: [0, 0, 0, 0, 0, 0, 0], clutch: true}    # clutch: index
      - {at_s: 12.0, offset: [5, 0, 0, 0, 0, 0, 0]}      # the hand moves, the robot stays
      - {at_s: 12.5, offset: [5, 0, 0, 0, 0, 0, 0], clutch: false}  # re-engage: no jump
      - {at_s: 13.5, offset: [5, 0, -10, 0, 0, 0, 0]}    # touch again
      - {at_s: 18.0, offset: [5, -10, -10, 0, 0, 0, 0]}  # slow slide; a source stops and returns
      - {at_s: 19.0, offset: [5, -10, 0, 0, 0, 0, 0]}    # lift off
    # Longer runs (fault plans, the soak) repeat the session every 21 s: the hand goes back
    # to the centre from 19 to 21 s (minimum jerk), then the script starts again.
    script_repeat_s: 21.0

dds:
  device_name: cdhd           # topic prefix: cdhd/measured_cp, cdhd/servo_cf, ... ([A-Za-z0-9_/.-], 1 to 64)
  stream_qos: light           # 1 kHz streams: spec (DDS deadline/liveliness on the wire, any peer)
                              # or light (reader-layer deadline, ~3x lower round trip; peers
                              # must use the cdhd.stream.light profiles too), --stream-qos

enable_on_start: false        # --enable

# Force sources on <dev>/servo_cf, keyed by id (at most 8). Limits after the gain; a sample
# beyond the reject_* bounds (or non-finite) is rejected and counted. Fades are linear: no
# force step. Ranges: gain [0, 10]; max_force_n and reject_force_n [0.1, 100] N (reject
# default 100); max_moment_nm and reject_moment_nm [0.01, 5] N·m (reject default 5);
# max_grasp_nm and reject_grasp_nm [0.01, 1] N·m (reject default 1); fade_out_s and
# fade_in_s [0.01, 10] s and at least 4 loop periods; hold_s [0.0005, 1] s and at
# least 2 loop periods; max_pose_age_s [0.001, 1] s; max_stamp_skew_s [0.001, 3600] s.
#
# Hold: a source's last command is held through gaps up to hold_s, so transport and
# scheduling jitter is not felt; only a source silent beyond it fades out. 50 ms: longer than
# the scheduling gaps measured on a loaded 2-core VM (up to ~10 ms between samples), and
# shorter than the period of the fastest force changes an operator follows (~10-20 Hz, 50-100
# ms), so a real stop is still cut within one of them. A missed DDS deadline is counted and
# reported, but does not by itself cut the force.
# Force sources on <dev>/servo_cf (keys as in deploy/master/master.yaml): 1 the echo
# (optional test spring), 2 the mapper (the robot's measured wrench), 3 the virtual
# environment. Each is held through gaps up to hold_s, fades out beyond it and fades in
# when it returns: no force step.
sources:
  - name: echo
    id: 1
    gain: 1.0
    max_force_n: 10.0
    max_moment_nm: 0.5
    max_grasp_nm: 0.2
    fade_out_s: 0.05
    fade_in_s: 0.5
    hold_s: 0.05
  - name: mapper
    id: 2
    gain: 1.0
    max_force_n: 10.0
    max_moment_nm: 0.5
    max_grasp_nm: 0.2
    fade_out_s: 0.05
    fade_in_s: 0.5
    hold_s: 0.05
  - name: environment
    id: 3
    gain: 1.0
    max_force_n: 10.0
    max_moment_nm: 0.5
    max_grasp_nm: 0.2
    fade_out_s: 0.05
    fade_in_s: 0.5
    hold_s: 0.05
