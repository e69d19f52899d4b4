# cdhd-mapper: master -> slave-robot mapping (docs/remote.md). Every key is optional (the
# built-in default is what is written here); ranges in brackets; errors name the field.
device: cdhd                  # master device name (topic prefix)
device_id: 0                  # [0, 4294967295]: accept only this device id (0: derived from device)
robot: psm1                   # robot name (topic prefix)
robot_id: 0                   # [0, 4294967295]: robot id (0: derived from robot)
name: mapper                  # node name: <name>/status
source_id: 2                  # [1, 4294967295]: the mapper's servo_cf key (the master's source id)
rate_hz: 1000                 # [100, 4000] Hz: loop rate
status_rate_hz: 50            # [1, 200] Hz: <name>/status rate
stream_qos: spec              # spec | light: cdhd.stream.light profiles on the 1 kHz streams (every peer too)

realtime:
  priority: 0                 # [0, 99]: SCHED_FIFO priority of the loop thread (0: normal)
  dds_priority: 0             # [0, 98], below priority when that is > 0: SCHED_FIFO of every DDS thread (0: normal)
  lock_memory: false          # mlockall
  cpu: -1                     # [-1, 1023]: pin the loop thread (-1: no pinning)
  spin_us: 0                  # [0, 500] µs: spin before each period (0: sleep only)
  isolate_cpu: true           # keep the process's other threads off the pinned CPU

mapping:
  translation_scale: 0.5      # [0.001, 10]: robot m per master m (a 43 mm master cube: ~21 mm of tool motion)
  rotation_scale: 1.0         # [0, 2]: fraction of the master's rotation (1 with alignment: absolute)
  registration:               # p_B = R_BD p_D + t_BD
    rotation_rpy_deg: [0, 0, 0]     # [-360, 360] deg: R_BD = Rz(yaw) Ry(pitch) Rx(roll)
    translation_m: [0, 0, 0]        # [-10, 10] m: t_BD (cancels in the clutch-indexed mapping)
    tool_rpy_deg: [0, 0, 0]         # [-360, 360] deg: R_HT, handle axes -> tool axes
  alignment:
    required: true                  # follow only once master and tool orientations agree
    tolerance_deg: 15               # [0.1, 180] deg
    guide_stiffness_nm_per_rad: 0.0 # [0, 5] N·m/rad: guiding torque on the handle (0: off)
    guide_max_torque_nm: 0.05       # [0, 1] N·m
  jaw:                              # jaw = clamp(offset + gain * grasp, min, max)
    gain: 1.0                       # [-10, 10] rad/rad
    offset_rad: 0.0                 # [-3.2, 3.2] rad
    min_rad: 0.0                    # [-3.2, 3.2] rad
    max_rad: 1.2                    # [-3.2, 3.2] rad
    rate_rad_s: 6.0                 # [0.01, 100] rad/s: while following
    catchup_rate_rad_s: 1.0         # [0.01, 100] rad/s: after engaging, until the jaw meets the grasp
  workspace:                        # robot goal box in the robot base frame
    min_m: [-0.15, -0.15, -0.25]    # [-5, 5] m
    max_m: [0.15, 0.15, 0.05]       # [-5, 5] m
    lock_translation: false
    lock_rotation: false
  require_presence: true            # follow only with the presence button
  force:                            # robot wrench -> master servo_cf
    force_scale: 1.0                # [0, 10]: master N per robot N
    torque_scale: 0.0               # [0, 10]: master N·m per robot N·m
    grasp_scale: 1.0                # [0, 10]: master grasp N·m per robot jaw N·m
    cutoff_hz: 40                   # [0.1, 500] Hz: first-order low-pass
    max_force_n: 5.0                # [0, 50] N
    max_torque_nm: 0.2              # [0, 5] N·m
    max_grasp_nm: 0.1               # [0, 1] N·m
    fade_s: 0.2                     # [0.001, 10] s: fade in / out, no force step
  master_hold_s: 0.05               # [0.002, 1] s: master silent longer -> HOLDING, no force
  robot_hold_s: 0.05                # [0.002, 1] s: robot silent longer -> HOLDING, force faded out
