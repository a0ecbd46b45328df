# The lab mock-up, and 2 s into the walk someone drops a towel (cloth, μ 0.15 on the tiles) on the
# tiles where the right foot is about to step (issue 22). Planned once from the start's view, the
# robot steps on it; a robot that keeps looking and replans goes around it.
name: towel_dropped
floor:
  - {material: wood,    x: [-0.6, 1.6], y: [0.0, 1.0]}
  - {material: ceramic, x: [-0.6, 1.6], y: [-1.0, 0.0]}
true_friction: {cloth: 0.15}
obstacles: []
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [1.0, 0.1, 0.0], right: [1.0, -0.1, 0.0]}
changes:
  - {at_s: 2.0, floor: [{material: cloth, x: [0.42, 0.78], y: [-0.4, -0.02]}], obstacles: []}
