# cdhd-robot-sim for the whole system (cdhd-launch, system.yaml): deploy/remote/robot_sim.yaml
# with the tissue and the graspable object placed for the scripted session. The tool starts at
# (0, 0, -0.05) m; the mapper (mapper.yaml, scale 1) moves it like the handle: the session's
# 10 mm press (master.yaml) goes 2.5 mm into the tissue plane 7.5 mm below the start, and the
# pinch at the start position closes the jaw on the object there.
robot: psm1                   # robot name: topic prefix and <robot>/status
robot_id: 0                   # [0, 4294967295]: robot id on every sample (0: derived from robot)
backend: sim                  # the simulator (a real robot's driver is another RobotBackend)
rate_hz: 1000                 # [100, 4000] Hz: loop and publication rate
status_rate_hz: 50            # [1, 200] Hz
command_hold_s: 0.05          # [0.002, 1] s: servo_cp silent longer -> the tool holds where it is
stream_qos: spec              # spec | light: cdhd.stream.light profiles (every peer too)

realtime:
  priority: 0                 # [0, 99]
  dds_priority: 0             # [0, 98], below priority when that is > 0 (0: normal)
  lock_memory: false
  cpu: -1                     # [-1, 1023]
  spin_us: 0                  # [0, 500] µs
  isolate_cpu: true

sim:
  dynamics: second-order      # second-order or first-order, per axis
  bandwidth_hz: 8             # [0.1, 100] Hz: natural frequency (second order) / corner (first)
  damping_ratio: 1.0          # [0.05, 5]: second order
  max_velocity: 0.5           # [0.001, 10] m/s
  max_acceleration: 10        # [0.01, 1000] m/s²
  max_angular_velocity: 6     # [0.01, 100] rad/s
  max_angular_acceleration: 100   # [0.1, 10000] rad/s²
  jaw_bandwidth_hz: 10        # [0.1, 100] Hz: first order
  max_jaw_rate: 6             # [0.01, 100] rad/s
  jaw_servo_stiffness: 1.0    # [0.001, 100] N·m/rad: the jaw servo against an object
  jaw_min: 0.0                # [-3.2, 3.2] rad
  jaw_max: 1.5                # [-3.2, 3.2] rad
  initial_position: [0, 0, -0.05]   # [-5, 5] m
  initial_rpy_deg: [0, 0, 0]        # [-360, 360] deg
  initial_jaw: 0.5                  # rad, within [jaw_min, jaw_max]
  tissues:                    # at most 8; spring-damper normal force, stick/slip friction
    - shape: plane
      point: [0, 0, -0.0575]  # m: 7.5 mm below the tool's start
      normal: [0, 0, 1]       # outward
      stiffness: 600          # [0, 1e5] N/m
      damping: 2              # [0, 1e3] N·s/m
      tangential_stiffness: 300   # [1, 1e5] N/m
      tangential_damping: 1   # [0, 1e3] N·s/m
      static_friction: 0.6    # [0, 5]
      kinetic_friction: 0.4   # [0, 5], <= static_friction
      stick_velocity: 0.002   # [0, 1] m/s
    - shape: sphere
      point: [0.08, 0, -0.05] # centre, m: off the session's path
      radius: 0.02            # [1e-4, 1] m
      stiffness: 500
      damping: 2
      tangential_stiffness: 500
      tangential_damping: 1
      static_friction: 0.3
      kinetic_friction: 0.2
      stick_velocity: 0.002
  grasp_object:               # a deformable ball the jaws can squeeze
    enabled: true
    position: [0, 0, -0.05]   # m: at the tool's start
    reach_m: 0.01             # [1e-4, 0.1] m: tip this close: the object is between the jaws
    width_m: 0.0042           # [1e-4, 0.1] m: touched at jaw 0.42 rad (the session opens 0.48)
    jaw_length_m: 0.01        # [0.001, 0.1] m: the jaws touch it at 2 asin(width / 2 length)
    stiffness_nm_per_rad: 1.0 # [0, 100] N·m/rad
    damping_nms_per_rad: 0.002    # [0, 10] N·m·s/rad
