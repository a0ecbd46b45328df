# Outdoors: an asphalt path with grass on both sides and a water puddle on the path. Water is
# untraversable (μ point mass at 0 for the planner; physically a wet surface with μ = 0.05).
name: outdoor_puddle
floor:
  - {material: grass,   x: [-1.0, 3.0], y: [-1.5, 1.5]}
  - {material: asphalt, x: [-1.0, 3.0], y: [-0.6, 0.6]}
  - {material: water,   x: [0.6, 1.2],  y: [-0.35, 0.25]}
obstacles: []
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [2.0, 0.1, 0.0], right: [2.0, -0.1, 0.0]}
