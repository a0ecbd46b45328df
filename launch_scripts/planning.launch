<launch>
  <!-- Planning: the footstep planner service on a friction map fused from /friction/cloud (the
       robot's body removed with /joint_states and tf) and the whole-body planner that turns each
       /footstep_plan into /whole_body_trajectory. -->
  <arg name="planner" default="friction" doc="friction (chance-constrained) or blind (assumes high friction)"/>
  <arg name="time_budget" default="60.0" doc="footstep planning time budget [s]"/>
  <arg name="frame_id" default="map" doc="frame the footsteps are planned in"/>
  <arg name="scenario" default="" doc="scenario YAML whose obstacles join the whole-body collision environment ('' = floor only)"/>
  <arg name="look_ahead" default="false" doc="the head looks at the steps ahead while walking (wholebody/gaze.py; bringup sets it with replan)"/>
  <arg name="use_mesh" default="true" doc="the whole-body collision environment includes the newest /friction/mesh (tf into frame_id)"/>
  <arg name="map_max_voxels" default="1000000" doc="voxels the friction map keeps (those observed longest ago go first)"/>
  <arg name="map_max_age" default="60.0" doc="[s] clouds stamped longer than this before the newest leave the map"/>
  <arg name="map_recency" default="2.0" doc="[s] under map_policy fuse, a cloud weighs exp(-age / map_recency) behind the newest: newer views outweigh older ones where the world changed (0 = every view alike)"/>
  <arg name="map_change_views" default="0" doc="under map_policy fuse, this many consecutive views that contradict a voxel's fused class probabilities (total variation above map_change_distance) and agree with each other replace them, while a segmentation's flicker stays pooled: friction that comes back (a towel picked up) shows after 2 views instead of ~6 s of them (0 = off, the default: planning/friction_map.py says why)"/>
  <arg name="map_change_distance" default="0.5" doc="total-variation distance between a view's class probabilities and the voxel's that counts as a contradiction, in (0, 1)"/>
  <arg name="map_policy" default="" doc="how a map voxel seen by several clouds is fused: fuse (the class probabilities of every view; the default when empty), or one observation wins: nearest (to the camera), newest or lowest (friction)"/>
  <arg name="sole_friction" default="" doc="the friction under a sole: mixture (the quantile of the sole's mean class probabilities) or minimum (the lowest point quantile); empty = config/planner.yaml terrain.sole_friction"/>
  <arg name="zero_veto" default="" doc="sole_friction mixture: a point whose zero-friction probability is at least this gives any sole over it Q = 0 (empty = config/planner.yaml terrain.zero_veto, 1.0: certain ground only; > 1: off)"/>
  <arg name="zero_border" default="" doc="sole_friction mixture: [m] regions the map reads as zero-friction are grown by this and veto soles too (empty = config/planner.yaml terrain.zero_border, 0: off; planning/zero_border.py)"/>
  <arg name="friction_closing" default="" doc="[m] (empty = config/planner.yaml terrain.friction_closing) sole_friction minimum only: radius of the closing of the friction quantiles before the minimum under a sole: low-friction specks thinner than twice this are ignored (0 = none, DESIGN.md's plain minimum)"/>
  <arg name="max_head_speed" default="0.2" doc="[rad/s] clouds taken while the neck moved faster than this are not fused (0 = no check)"/>
  <arg name="self_filter" default="true" doc="remove the robot's body from clouds (/joint_states + tf at each cloud's stamp)"/>
  <arg name="oracle" default="" doc="step costs and timings: tables (the whole-body pipeline's, built by friction_walk build-oracle) or physical (the explicit model); empty = config/planner.yaml oracle.kind"/>
  <arg name="friction_memory" default="" doc="friction memory file (.npz; created if missing): plans believe what executed footsteps taught, and /friction/contact_observations teach it ('' = none)"/>
  <arg name="failed_plan_dir" default="" doc="folder where each failed plan's map and request are written, for `friction_walk replan` ('' = off)"/>
  <node pkg="friction_walk" type="footstep_planner_node" name="footstep_planner" output="screen">
    <param name="planner" value="$(arg planner)"/>
    <param name="time_budget" value="$(arg time_budget)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="map_max_voxels" value="$(arg map_max_voxels)"/>
    <param name="map_max_age" value="$(arg map_max_age)"/>
    <param name="map_recency" value="$(arg map_recency)"/>
    <param name="map_change_views" value="$(arg map_change_views)"/>
    <param name="map_change_distance" value="$(arg map_change_distance)"/>
    <param if="$(eval map_policy != '')" name="map_policy" value="$(arg map_policy)"/>
    <param name="self_filter" value="$(arg self_filter)"/>
    <param name="max_head_speed" value="$(arg max_head_speed)"/>
    <param if="$(eval sole_friction != '')" name="sole_friction" value="$(arg sole_friction)"/>
    <param if="$(eval friction_closing != '')" name="friction_closing" value="$(arg friction_closing)"/>
    <param if="$(eval zero_veto != '')" name="zero_veto" value="$(arg zero_veto)"/>
    <param if="$(eval zero_border != '')" name="zero_border" value="$(arg zero_border)"/>
    <param if="$(eval oracle != '')" name="oracle" value="$(arg oracle)"/>
    <param name="friction_memory" value="$(arg friction_memory)"/>
    <param name="failed_plan_dir" value="$(arg failed_plan_dir)"/>
  </node>
  <node pkg="friction_walk" type="wholebody_node" name="wholebody_planner" output="screen">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="look_ahead" value="$(arg look_ahead)"/>
    <param name="use_mesh" value="$(arg use_mesh)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
  </node>
</launch>
