# Outdoors as scenarios/outdoor_puddle.yaml (asphalt path, grass either side), but the goal stance
# stands squarely in a water puddle 1.2 m ahead of the start: no plan is RIGHT here, and the reason
# must be the goal on water. The goal soles (0.24 x 0.13 m, feet 0.2 m apart) span x 1.08-1.32,
# y -0.165-0.165: on water with >= 0.28 m margin. Start on asphalt, as in outdoor_puddle.
name: goal_on_water
floor:
  - {material: grass,   x: [-1.0, 3.0], y: [-1.5, 1.5]}
  - {material: asphalt, x: [-1.0, 3.0], y: [-0.6, 0.6]}
  - {material: water,   x: [0.8, 1.6],  y: [-0.45, 0.45]}
obstacles: []
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [1.2, 0.1, 0.0], right: [1.2, -0.1, 0.0]}
