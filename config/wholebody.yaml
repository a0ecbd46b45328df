# Whole-body planning (DESIGN.md section 4, paper IV-B/IV-C): trajectory optimization of eq. (6),
# interpolation and FFT-based ZMP stabilization. Units: [m], [rad], [s], [N], [N·m], [Hz].
# Loaded by friction_walk.wholebody.params.load_wholebody_params; every key has the default shown.

cost:
  torque_weight: 1.0e-4     # [1/(N²·m²·s)] scale of f_cost = Σ_t Δt_t ‖τ_static(q_t)‖² in the objective.
                            # Small enough that α·(hinge in metres) outweighs f_cost's pull: then the
                            # hinge acts as an exact penalty and the links keep d_safe (at 1e-3 a 5 cm
                            # obstacle was cleared by 2 cm only)
  velocity_weight: 0.1      # [1/rad²] Σ ‖joints_{t+1} - joints_t‖²: smooth waypoints, no free null space
  moment_length: 1.0        # [m] ℓ of the double-support wrench norm ‖f‖² + ‖m‖²/ℓ² (1 = plain minimum norm)
  pelvis_height: 0.76       # [m] base_link height above which a cost applies: knees stay bent, so the
                            # waist can shift by leg IK (f_cost alone straightens them); lower is free
  pelvis_height_weight: 1.0e4   # [1/m²] weight of max(0, z_base - pelvis_height)² (a soft bound: a hard
                                # one is always active against f_cost and makes the QPs degenerate)
  base_orientation_weight: 10.0 # [1/rad²] weight of base pitch² + (base yaw - mean sole yaw)²: f_cost alone
                                # leans the pelvis 20° and twists it 14° (0 turns this off)
  sole_pressure: corners    # f_RCOF counts the moment that spins a sole about its normal, held with the
                            # lever of how the sole presses (wholebody/evaluation.py): corners = the
                            # half diagonal, 0.137 m (PyBullet holds the rigid box foot at its four
                            # corners); uniform = 0.073 m (a compliant sole, a real robot's). Rebuild
                            # the oracle tables after a change

collision:
  alpha: 50.0               # [1/m] α of eq. (6): weight of the hinge max(0, d_safe - signed distance)
  d_safe: 0.025             # [m] safety distance of the hinge (paper: 2.5 cm)
  check_distance: 0.03      # [m] pairs farther than d_safe + this are left out of a linearization
  swept: true               # continuous term: swept volume (convex hull) of each link between waypoints
  cylinder_sides: 12        # link cylinders become circumscribed prisms of this many sides (coal is robust
                            # on polytopes; the swept hull needs vertices)
  floor_thickness: 0.1      # [m] the floor is a box whose top face is z = 0
  # a triangle mesh (the mesh node's /friction/mesh) becomes convex pieces (wholebody/mesh_obstacles.py):
  mesh_ground_tolerance: 0.01   # [m] mesh points at most this high above z = 0 are the ground, which the
                                # floor box already is (feet in contact are exempt from it); above: obstacles
  mesh_resolution: 0.01     # [m] triangles are sampled this finely; each column this wide keeps its highest point
  mesh_cell_size: 0.05      # [m] the columns of one xy cell this wide make one convex piece (solid to the ground)
  mesh_margin: 0.5          # [m] only the part of the mesh over the stances' bounding box grown by this is used
  mesh_max_height: 2.0      # [m] mesh points higher than this are left out (the robot is 1.5 m tall)

constraints:
  com_margin: 0.03          # [m] COM xy stays this far inside the support polygon
  velocity_limit_scale: 1.0 # fraction of the URDF joint velocity limits; the Hermite peak (1.5 x mean) is accounted for
  fixed_joints: [neck_yaw, neck_pitch]   # held at the start posture (the head camera keeps its view)
  vertical_swing: true      # a foot in the air is level and over the placement it left (start of single
                            # support) or will land on (midstance): vertical lift-off and touch-down, no scuffing

sqp:                        # trajopt's method (Schulman et al. 2014, Alg. 1)
  initial_trust: 0.1        # [m or rad] trust-region half width on every variable step
  max_trust: 0.3            # [m or rad] the box never grows beyond this
  min_trust: 1.0e-4         # below this the convexification is given up (penalty increase or stop)
  trust_shrink: 0.1
  trust_expand: 1.5
  improve_ratio: 0.25       # accept a step when true / model merit improvement exceeds this
  initial_penalty: 10.0     # μ of the ℓ1 exact penalty
  penalty_scale: 10.0       # μ ← μ · this while constraints are violated
  max_penalty: 1.0e5
  multiplier_margin: 1.5    # μ ≥ this × the largest multiplier of a QP solved with hard constraints
  max_iterations: 80        # QP solves in all
  constraint_tolerance: 1.0e-4   # [m or rad] max violation counted as satisfied
  min_model_improve: 1.0e-4      # convexification converged when the model improves less than this ...
  min_model_improve_frac: 1.0e-3 # ... or than this fraction of the merit (0.1 %)
  proximal_weight: 1.0e-2   # ½ ρ ‖δ‖² added to each QP model (damps directions with no curvature)
  second_order_correction: true  # after each step, put the feet back on their targets by analytic leg IK
  qp_solver: piqp           # piqp: PIQP's sparse interior point (about 15 iterations a QP, whatever the
                            # length, so the optimization grows linearly with the stances); osqp: ADMM
                            # (800-1300 iterations a QP, more on longer plans)
  piqp_eps: 1.0e-6          # PIQP absolute tolerance (relative: a tenth of it)
  osqp_eps: 1.0e-3          # OSQP absolute and relative tolerances (the correction step and the
                            # next QP take up what an inexact step leaves)
  osqp_max_iter: 20000

initial_guess:
  lift_height: 0.035        # [m] swing sole above its old placement at the start of single support
  swing_height: 0.05        # [m] swing sole above its new placement at midstance of single support
  com_iterations: 4         # pelvis corrections that put the COM over the support centre
  height_drops: [0.0, 0.02, 0.04, 0.06, 0.08]   # [m] pelvis lowerings tried where the legs do not reach

stabilization:
  sample_rate: 200.0        # [Hz] dense trajectory rate
  pad_start: 1.0            # [s] the first posture held before the motion (the FFT solution anticipates)
  pad_end: 1.5              # [s] the last posture held after it
  zmp_tolerance: 0.005      # [m] stop when the max ZMP error is below this
  max_iterations: 20
  gain: 1.1                 # waist shift = gain · ΔX of the cart-table solution (the COM moves ~10 % less
                            # than the waist: the legs stay behind): 3 corrections instead of 4

gaze:                       # where the head looks while walking (wholebody/gaze.py)
  enabled: false            # on for walks that replan (run-scenario --replan, bringup replan:=true): only they
                            # use what the camera sees while walking; a one-shot walk keeps the head still
  lookahead_m: 0.8          # [m] at the first stance to come this far from the pelvis (none: the standing view)
  time_constant_s: 0.4      # [s] critically damped neck filter
  max_rate: 0.15            # [rad/s] neck speed cap: the live footstep planner drops views above 0.2 rad/s
  iterations: 6             # pointing corrections per sample
