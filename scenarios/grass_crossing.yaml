# A carpet floor crossed by a broad strip of grass whose true friction (0.38) is just above what the
# planner may count on there: grass's (1-η)-quantile, 0.365 (N(0.53, 0.10²), η = 0.95). The strip
# spans the whole floor, so there is no way around it. The friction-aware robot walks fast on the
# carpet and slows down on the grass; a friction-blind one (--planner blind) keeps its fast steps
# on the grass, whose friction cannot hold them, and slips (issue 19).
name: grass_crossing
floor:
  - {material: carpet, x: [-0.6, 2.8], y: [-1.0, 1.0]}
  - {material: grass,  x: [0.6, 1.5],  y: [-1.0, 1.0]}
true_friction: {grass: 0.38}
obstacles: []
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [2.2, 0.1, 0.0], right: [2.2, -0.1, 0.0]}
