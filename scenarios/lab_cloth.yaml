# lab_wood_ceramic with a flat piece of cloth laid on the ceramic tiles where the first plan puts
# the right foot (the paper's second mock-up experiment). Cloth is untraversable for the planner
# (μ point mass at 0); physically it slides on the tiles with μ = 0.15.
name: lab_cloth
floor:
  - {material: wood,    x: [-0.6, 1.6], y: [0.0, 1.0]}
  - {material: ceramic, x: [-0.6, 1.6], y: [-1.0, 0.0]}
  - {material: cloth,   x: [0.35, 0.75], y: [-0.45, -0.05]}
true_friction: {cloth: 0.15}
obstacles: []
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [1.0, 0.1, 0.0], right: [1.0, -0.1, 0.0]}
