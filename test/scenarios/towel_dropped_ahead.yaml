# scenarios/towel_dropped.yaml with the towel (cloth, μ 0.15 on the tiles) dropped 0.5 s into the
# walk instead of 2 s: for the live rostest bringup_towel_dropped_replan.test (issue 22). The
# shipped scene's towel lands 1.3 s before the right foot does, under it; the live chain needs
# about a second to see a change (camera at 2 Hz, rendering, perception, the friction map) and
# another to plan around it, so no live robot that cannot abort a swing can avoid that one. This
# one lands 2.8 s before, on the same spot.
name: towel_dropped_ahead
floor:
  - {material: wood,    x: [-0.6, 1.6], y: [0.0, 1.0]}
  - {material: ceramic, x: [-0.6, 1.6], y: [-1.0, 0.0]}
true_friction: {cloth: 0.15}
obstacles: []
start: {left: [0.0, 0.1, 0.0], right: [0.0, -0.1, 0.0]}
goal:  {left: [1.0, 0.1, 0.0], right: [1.0, -0.1, 0.0]}
changes:
  - {at_s: 0.5, floor: [{material: cloth, x: [0.42, 0.78], y: [-0.4, -0.02]}], obstacles: []}
