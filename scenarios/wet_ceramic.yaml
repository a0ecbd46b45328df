# The lab mock-up with a wet stretch of tiles (issue 21): it looks like the ceramic around it, so
# perception and the table give it ceramic's friction, but PyBullet holds only 0.2 there. The
# walk's right foot crosses it. Learning from executed steps must find it; the dry ceramic beyond
# it and the wood keep their table friction.
name: wet_ceramic
floor:
  - {material: wood,    x: [-0.6, 1.6], y: [0.0, 1.0]}
  - {material: ceramic, x: [-0.6, 1.6], y: [-1.0, 0.0]}
  - {material: ceramic, x: [0.3, 0.75], y: [-0.6, 0.0], true_friction: 0.2}
obstacles: []
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [1.0, 0.1, 0.0], right: [1.0, -0.1, 0.0]}
