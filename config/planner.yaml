# Footstep planner (paper section IV-A; DESIGN.md section 4). Units: [m], [rad], [s].
eta: 0.95                  # chance-constraint level: P(RCOF <= mu) >= eta, planned with Q_{1-eta}
terrain:
  voxel_size: 0.04         # [m] resolution of candidate contact positions (cloud voxel grid)
  cloud_spacing: 0.01      # [m] point spacing of the ground-truth cloud of a scenario
  min_support: 0.9         # fraction of the sole that must rest on points near its plane
  height_tolerance: 0.01   # [m]
  support_cell: 0.025      # [m]
  sole_friction: mixture   # the friction under a sole (DESIGN.md section 4): mixture = the (1-eta)-quantile
                           # of the class probabilities averaged over the sole's points (a strip of
                           # cloth or water holding >= 1-eta of the sole still gives 0; thin pixel
                           # noise does not); minimum = the lowest per-point quantile (stricter)
  zero_veto: 1.0           # mixture rule: a point under the (grown) sole whose zero-friction probability
                           # is >= this gives the sole friction 0 (ground known for certain to be cloth,
                           # water, ...: never stood on, not even with a corner); > 1 turns it off.
                           # /friction/cloud carries probabilities in steps of 1/255, so over ROS a
                           # point reads 1.0 from about 0.998 on
  zero_border: 0.0         # [m] mixture rule: regions read as zero-friction (zero_region over a disc of
                           # radius zero_speck) grown by this veto soles too (planning/zero_border.py):
                           # a segmentation blurs a cloth's border, so a sole's corner on it would pass
                           # the mixture. 0 = off: ground truth's borders are sharp; run-scenario and
                           # bringup set 0.03 when planning from SegNet (SEGMENTATION_ZERO_BORDER)
  zero_region: 0.3         # zero-friction probability from which a point belongs to a region (zero_border)
  zero_speck: 0.06         # [m] a region must hold a disc of this radius to count (12 cm across; the
                           # smallest piece laid before the robot in training views is 25 cm): thinner
                           # ones are pixel noise
  friction_closing: 0.0    # [m] minimum rule only: radius of a closing of the quantiles before the
                           # minimum; low-friction specks thinner than twice this are ignored, wider
                           # regions kept to their borders (planning/friction_closing.py); 0 = none
stance:
  yaw_count: 32            # size of the global discrete yaw set (0.196 rad apart)
  # reachable region of the swing sole frame relative to the stance sole frame (left foot
  # relative to the right; mirrored for the right foot) — the robot's empirical stance limits
  step_x: [-0.08, 0.20]    # [m] forward: 0.20 m is the longest step the whole-body pipeline keeps
                           # inside the legs' reach (0.66 m hip to ankle) at every sampled timing;
                           # at 0.25 m its ZMP compensation moves the waist out of reach (bench_gait.py)
  step_y: [0.18, 0.30]     # [m] lateral (sole centres; soles are 0.13 m wide)
  step_yaw: [-0.25, 0.25]  # [rad] relative yaw
  foot_clearance: 0.02     # [m] minimum gap between the two soles
  swing_height: 0.06       # [m] height of the swing foot's bounding box above the floor
  trunk_box: [0.30, 0.45, 1.20, 0.25]  # [m] length, width, height, bottom above the floor of the trunk/COM box
  obstacle_height: 0.03    # [m] cloud points this far above the floor count as obstacles
  friction_margin: 0.015   # [m] the friction under a sole is read over the sole grown by this: a
                           # slippery strip thinner than the cloud spacing still counts (not
                           # for the start soles of a standing robot: they already hold)
goal:
  position_tolerance: 0.02 # [m] each sole within this of its goal (run-scenario judges 5 cm)
  yaw_tolerance: 0.18      # [rad] (about 10 degrees)
  start_radius: 0.10       # [m] the robot's own feet hide the ground under the start stance: with
                           # class probabilities, each hidden point (start_margin) takes the mean
                           # probabilities of the seen floor within this radius of the seen floor
                           # point nearest to it; where a start sole still cannot be judged on its own
                           # points, its friction is that of the ground seen within this radius, by
                           # the sole rule (mixture: the quantile of the mean class probabilities
                           # there; minimum: the lowest quantile)
  start_margin: 0.30       # [m] ground the camera cannot see this close to the start soles is assumed
                           # to be the soles' plane with the nearest seen point's friction
search:
  initial_epsilon: 2.0     # ARA* initial inflation of the heuristic
  epsilon_step: 0.5        # decrement per anytime iteration
  time_budget: 60.0        # [s]
blind_friction: 1.0        # the friction every surface is assumed to have by the friction-blind planner
oracle:
  kind: tables             # physical: the explicit LIPM + statics model (planning/oracle.py);
                           # tables: what the whole-body pipeline made of sampled transitions
                           # (planning/oracle_tables.py, built by `friction_walk build-oracle`)
  tables: models/oracle_tables.npz   # the tables file (relative paths: to the package root)
  rcof_margin: 1.2         # the tables' f_RCOF times this must fit under Q: each transition was sampled
                           # inside a steady walk, and inside real plans (other neighbours, turns, sideways
                           # swings) the pipeline made up to this much more of it (README); 1 = none
  # the physical model's parameters (the tables carry their own timings and RCOFs; with them the
  # least friction a stance can stand on is the tables' least f_RCOF)
  timings: [0.5, 0.6, 0.7, 0.8, 1.0, 1.2]   # [s] candidate values of each of dt and dt'
  rcof_floor: 0.05         # RCOF a stance needs at rest (internal lateral forces of a wide stance)
  # build-oracle's sample grid: the moving sole relative to a left stance sole, [first, last, count]
  # (x spans both signs: a lift reads the other sole's pose, the mirror of a step's)
  grid:
    x: [-0.20, 0.20, 9]    # [m] (5 cm apart; covers stance.step_x and its mirror image)
    y: [-0.30, -0.18, 3]   # [m] (the right sole: negative)
    yaw: [-0.25, 0.25, 3]  # [rad]
    timings: [0.25, 0.3, 0.4, 0.55, 0.8, 1.2, 1.6]   # [s] each of dt and dt' (49 pairs): from the fastest
                           # the pipeline walks (a 0.2 m step in 1 s, friction demand > 1) to the
                           # slowest that low-friction ground asks for
