# The simulated world: floor, textures, head camera, and how execution judges contacts and falls.
# Units: [m], [rad], [s], [N], [Hz].
floor:
  thickness: 0.05           # [m] floor patches are static boxes this thick, top face at z = 0
  background_friction: 0.5  # friction of the plain ground around the patches (label: no material)
textures:
  px_per_m: 256             # texture resolution on the floor [px/m]
  seed: 0                   # base seed; patch i uses seed + i
camera:                     # Multisense-SL-like head camera (left/right rectified pair)
  width: 1024               # [px] the SL's 1024x544 mode
  height: 544
  hfov_deg: 80.0            # [deg] horizontal field of view
  near: 0.05                # [m] clipping range
  far: 20.0
head_scan: [1.45, 1.0]     # [rad] neck pitches of the views perception merges before planning:
                           # down at the feet (0.2 m behind to 0.8 m ahead), then ahead (0.35-2 m)
lighting:
  direction: [0.6, 0.4, 1.0]  # towards the light, world frame
  shadow: true
execution:
  contact_normal_force: 60.0  # [N] a foot is "in contact" above this normal force (RCOF and slip):
                              # ~10 % of the weight, so touch-down transients do not count as RCOF
  fall_pelvis_height: 0.45    # [m] the robot has fallen when base_link drops below this
  fall_tilt: 0.8              # [rad] ... or when its tilt from upright exceeds this
  sample_rate: 200.0          # [Hz] report samples
