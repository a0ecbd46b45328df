# The 14 material classes of the paper (Table 1), in id order: the id of a material everywhere
# (label images, clouds, datasets) is its index in this list (DESIGN.md section 6).
#
# friction: normal p.d.f. N(mean, std^2) of the static friction coefficient between the robot's
#   sole and the material (dimensionless), from the paper's Table 1. std = 0 with mean = 0 is a
#   point mass at zero: the material is untraversable for the planner.
# physics_friction: the lateral friction PyBullet gives a floor patch of this material when the
#   scenario names no true friction. Default: the table mean. Materials with mean 0 cannot be 0 in
#   physics (nothing would stand still on them), so they get a small documented value instead.
# merges: raw labels of the source material datasets merged into this class (paper section V-A).
# color: display colour [R, G, B] (0-255) in material images.
materials:
  - {name: asphalt, friction: {mean: 0.74, std: 0.12}, merges: [asphalt, concrete, road], color: [80, 80, 80]}
  - {name: grass,   friction: {mean: 0.53, std: 0.10}, merges: [grass], color: [60, 160, 40]}
  - {name: rock,    friction: {mean: 0.80, std: 0.08}, merges: [rock], color: [130, 110, 90]}
  - {name: sand,    friction: {mean: 0.0,  std: 0.0},  merges: [sand], color: [230, 200, 120], physics_friction: 0.30}
  - {name: sky,     friction: {mean: 0.0,  std: 0.0},  merges: [sky], color: [135, 200, 250], physics_friction: 0.05}
  - {name: snow,    friction: {mean: 0.0,  std: 0.0},  merges: [snow], color: [245, 245, 255], physics_friction: 0.10}
  - {name: water,   friction: {mean: 0.0,  std: 0.0},  merges: [water], color: [30, 90, 200], physics_friction: 0.05}
  - {name: carpet,  friction: {mean: 0.82, std: 0.02}, merges: [carpet, rug, mat], color: [150, 40, 60]}
  - {name: ceramic, friction: {mean: 0.97, std: 0.05}, merges: [ceramic, tile], color: [220, 220, 200]}
  - {name: cloth,   friction: {mean: 0.0,  std: 0.0},  merges: [cloth, fabric], color: [200, 80, 200], physics_friction: 0.15}
  - {name: marble,  friction: {mean: 0.83, std: 0.15}, merges: [marble], color: [190, 190, 230]}
  - {name: metal,   friction: {mean: 0.80, std: 0.15}, merges: [metal], color: [160, 170, 180]}
  - {name: paper,   friction: {mean: 0.0,  std: 0.0},  merges: [paper, tissue, cardboard], color: [250, 240, 190], physics_friction: 0.20}
  - {name: wood,    friction: {mean: 0.88, std: 0.12}, merges: [wood], color: [160, 100, 50]}
# Why these physics values: sand 0.30 (loose granular surface under a rigid sole), snow 0.10
# (packed snow), water 0.05 (a wet smooth floor), cloth 0.15 (a loose cloth sliding on tiles, the
# paper's mock-up), paper 0.20 (paper sliding on a floor), sky 0.05 (never a floor; value only so
# that a patch named sky is still simulated).
