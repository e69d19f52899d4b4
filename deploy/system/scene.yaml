# cdhd-virtual-env scene of the whole system (cdhd-launch, system.yaml): deploy/scenes/default.yaml
# (docs/virtual_env.md), its mesh shared. Device base frame, SI units. Around the default
# design's workspace centre (0, -0.040, -0.010) m: the tray 7.5 mm below it is what the session's
# 10 mm press (master.yaml) touches and slides on; the sponge sits between the fingertips
# (the pinch); the handle never reaches the vessel, the tissue patch or the bone.
# Unknown or duplicate keys, values outside their range, unknown materials and keys that a
# shape does not use are errors naming the field (cdhd-virtual-env --scene-keys lists them).
units: m
tool_point: [0, 0, 0]          # m, platform frame: the handle touches with its centre

# Passive contact needs damping >= stiffness * period / 2 (0.5 ms at 1 kHz): see the docs.
materials:
  - {name: tray,   stiffness: 1500, damping: 2.0, static_friction: 0.5, dynamic_friction: 0.35}
  - {name: tissue, stiffness: 600,  damping: 1.5, static_friction: 0.6, dynamic_friction: 0.4}
  - {name: sponge, stiffness: 300,  damping: 1.0, static_friction: 0.8, dynamic_friction: 0.6}
  - {name: vessel, stiffness: 800,  damping: 1.5, static_friction: 0.2, dynamic_friction: 0.1}
  - {name: bone,   stiffness: 2000, damping: 2.5, static_friction: 0.2, dynamic_friction: 0.15}

objects:
  - name: tray                 # under the hand: touched at the bottom of the z motion
    shape: plane
    material: tray
    position: [0, 0, -0.0175]
    normal: [0, 0, 1]
  - name: tissue               # a wavy tissue patch (mesh) on the F1 (+x) side, facing -x
    shape: mesh
    mesh: ../scenes/tissue_patch.obj  # relative to this file; in mm, hence the scale
    scale: 0.001
    material: tissue
    position: [0.047, 0.022, -0.009]
    rpy_deg: [0, -90, 0]       # the patch's +z towards -x
  - name: sponge               # deformable object between the fingertips: the pinch
    shape: sphere
    material: sponge
    position: [0, 0.022, -0.0086]
    radius: 0.031
  - name: vessel               # a capsule across, above the handle centre
    shape: capsule
    material: vessel
    position: [0, -0.040, 0.0065]
    rpy_deg: [0, 90, 0]        # axis along x
    radius: 0.008
    half_length: 0.03
  - name: bone                 # a hard box on the F2 (-x) side
    shape: box
    material: bone
    position: [-0.060, 0.022, -0.009]
    half_extents: [0.010, 0.020, 0.020]
