# An indoor corridor of marble whose middle section is metal plate, with a strip of carpet along
# the left wall: marble and metal have wide friction distributions (σ = 0.15), carpet a narrow
# one, so a robust planner prefers the carpet when the required friction is high. A box on the
# right narrows the corridor.
name: low_friction_corridor
floor:
  - {material: marble, x: [-0.6, 3.0], y: [-0.7, 0.7]}
  - {material: metal,  x: [0.8, 1.8],  y: [-0.7, 0.7]}
  - {material: carpet, x: [-0.6, 3.0], y: [0.25, 0.7]}
true_friction: {marble: 0.45, metal: 0.40}
obstacles:
  - {center: [1.3, -0.55, 0.2], size: [0.4, 0.3, 0.4], yaw: 0.0}
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [2.5, 0.1, 0.0], right: [2.5, -0.1, 0.0]}
