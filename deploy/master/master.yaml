# cdhd-master configuration (master-side haptic process). Units: SI unless the key says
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
  backend: sim                # device URI <backend>[:<address>]; sim: the simulated device (--device sim)
  geometry: default.yaml      # a path, or a config shipped in deploy/configs
  sim:                        # the sim backend's own section (device.sim.*)
    motion: lissajous         # hold | lissajous
    # amplitude and centre: [x y z (mm), θx θy θz ρ (deg)]; centre defaults to the geometry's
    amplitude: [20, 15, 10, 3, 3, 3, 3]         # x y z [0, 1000] mm, θ [0, 180] deg, ρ [0, 90] deg
    frequency_hz: [0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35]  # each [0, 100] Hz
    encoder_resolution_mm: 0.001  # [1e-06, 1] mm
    noise_mm: 0.0005          # [0, 10] mm
    seed: 1                   # >= 0
    presence: true

dds:
  device_name: cdhd           # topic prefix: cdhd/measured_cp, cdhd/servo_cf, ... ([A-Za-z0-9_/.-], 1 to 64)
  stream_qos: spec            # 1 kHz streams: spec (DDS deadline/liveliness on the wire, any peer)
                              # or light (reader-layer deadline, ~3x lower round trip; peers
                              # must use the cdhd.stream.light profiles too), --stream-qos

enable_on_start: false        # --enable

# The run's verdict (docs/master.md): a missed budget is named in the summary and makes
# cdhd-master exit with 4; -1: not checked. Loop timing and deadline misses follow the
# machine's load (a loaded CI machine starves a process for hundreds of ms), so they are set
# per deployment, on the machine that runs it (e.g. an isolated real-time core: overrun
# fraction 0.001, jitter p99 200 µs); the losses are checked, generously.
budgets:
  max_overruns: -1              # [-1, 1e12] cycles over their period
  max_overrun_fraction: -1      # [-1, 1] overruns / cycles
  max_jitter_p99_us: -1         # [-1, 1e6] µs: period jitter p99
  max_deadline_misses_per_s: -1 # [-1, 1e6] 1/s per stream
  max_lost_fraction: 0.25       # [-1, 1] per source: lost on the wire / (received + lost)
  max_superseded_fraction: 0.25 # [-1, 1] poses superseded before sending / posted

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
sources:
  - name: echo
    id: 1                     # [1, 4294967295], unique
    gain: 1.0                 # [0, 10]
    max_force_n: 10.0         # [0.1, 100] N
    max_moment_nm: 0.5        # [0.01, 5] N·m
    max_grasp_nm: 0.2         # [0.01, 1] N·m
    reject_force_n: 100.0     # [0.1, 100] N
    reject_moment_nm: 5.0     # [0.01, 5] N·m
    reject_grasp_nm: 1.0      # [0.01, 1] N·m
    fade_out_s: 0.05          # [0.01, 10] s, >= 4 loop periods
    fade_in_s: 0.5            # [0.01, 10] s, >= 4 loop periods
    hold_s: 0.05              # [0.0005, 1] s, >= 2 loop periods: held through gaps this long
    max_pose_age_s: 0.05      # [0.001, 1] s: an answer to an older pose is rejected
    max_stamp_skew_s: 1.0     # [0.001, 3600] s: |source stamp - master clock| beyond is rejected
  - name: mapper              # cdhd-mapper: the slave robot's force (its default source id)
    id: 2
    gain: 1.0
    max_force_n: 10.0
    max_moment_nm: 0.5
    max_grasp_nm: 0.2
    fade_out_s: 0.05
    fade_in_s: 0.5
  - name: environment         # cdhd-virtual-env (its default source id)
    id: 3
    gain: 1.0
    max_force_n: 10.0
    max_moment_nm: 0.5
    max_grasp_nm: 0.2
    fade_out_s: 0.05
    fade_in_s: 0.5
