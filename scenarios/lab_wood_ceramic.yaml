# The paper's laboratory mock-up (Fig. 6): a wooden floor beside ceramic tiles. The robot starts in
# double support with its left foot on wood and its right foot on ceramic, and walks 1 m ahead to a
# goal with one foot on each.
name: lab_wood_ceramic
floor:
  - {material: wood,    x: [-0.6, 1.6], y: [0.0, 1.0]}
  - {material: ceramic, x: [-0.6, 1.6], y: [-1.0, 0.0]}
obstacles: []
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [1.0, 0.1, 0.0], right: [1.0, -0.1, 0.0]}
