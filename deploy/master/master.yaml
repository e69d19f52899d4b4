# cdhd-master configuration (master-side haptic process). Units: SI unless the key says
# otherwise (mm, deg). Unknown keys are errors.
loop:
  rate_hz: 1000               # 1000 default, up to 4000 (--rate)
  status_rate_hz: 100         # <dev>/status
  fault_hold_s: 2.0           # FAULT: hold t_min pretension this long, then motor power off
  max_cable_speed_mm_s: 2000  # a faster length change between two cycles is an encoder jump
  max_dpk_residual_mm: 0.5    # a larger DPK least-squares residual is a DPK failure
  velocity_cutoff_hz: 50      # low-pass of the finite-difference twist
  pause_on_presence_lost: true
  dpk_max_iterations: 30
  wrench: whole-hand          # whole-hand (default) or paper (docs/model.md §3)

realtime:
  priority: 80                # SCHED_FIFO priority of the loop thread (0: normal scheduling)
  lock_memory: true           # mlockall; a warning when not permitted
  cpu: 1                      # pin the loop thread to this CPU (-1: no pinning)
  isolate_cpu: true           # and keep every other thread of the process (DDS) off it
  spin_us: 100                # sleep until 100 µs before each period, then spin (0: sleep only)

device:
  backend: sim                # sim: the simulated device (--device sim)
  geometry: default.yaml      # a path, or a config shipped in deploy/configs
  sim:
    motion: lissajous         # hold | lissajous
    # amplitude and centre: [x y z (mm), θx θy θz ρ (deg)]; centre defaults to the geometry's
    amplitude: [20, 15, 10, 3, 3, 3, 3]
    frequency_hz: [0.5, 0.4, 0.3, 0.2, 0.25, 0.3, 0.35]
    encoder_resolution_mm: 0.001
    noise_mm: 0.0005
    seed: 1
    presence: true

dds:
  device_name: cdhd           # topic prefix: cdhd/measured_cp, cdhd/servo_cf, ...
  stream_qos: spec            # 1 kHz streams: spec (DDS deadline/liveliness on the wire, any peer)
                              # or light (reader-layer deadline, ~3x lower round trip; peers
                              # must use the cdhd.stream.light profiles too), --stream-qos

enable_on_start: false        # --enable

# Force sources on <dev>/servo_cf, keyed by id. Limits after the gain; a sample beyond the
# reject_* bounds (or non-finite) is rejected and counted. Fades are linear: no force step.
sources:
  - name: echo
    id: 1
    gain: 1.0
    max_force_n: 10.0
    max_moment_nm: 0.5
    max_grasp_nm: 0.2
    reject_force_n: 100.0
    reject_moment_nm: 10.0
    reject_grasp_nm: 5.0
    fade_out_s: 0.05
    fade_in_s: 0.5
    stale_after_s: 0.005
  - name: environment
    id: 2
    gain: 1.0
    max_force_n: 10.0
    max_moment_nm: 0.5
    max_grasp_nm: 0.2
    fade_out_s: 0.05
    fade_in_s: 0.5
