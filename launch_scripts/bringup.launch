<launch>
  <!-- Off the network: roscpp nodes (rosout, the mesh node) listen on every interface. To keep the
       graph to this machine, start it as  tools/confined.sh roslaunch friction_walk ...  (a network
       namespace with only loopback), or firewall the ROS ports (README: "Who can reach the graph"). -->
  <!-- Everything: the PyBullet robot in a scenario -> perception (SegNet, friction cloud) -> mesh ->
       footstep and whole-body planning -> execution in the simulator. The mission node scans with
       the head (config/world.yaml head_scan), waits for each view in the planner's friction map,
       plans (retrying with a new scan after a failure) to the scenario's goal, ~goal of the
       mission node, or a stance sent on /mission/goal. -->
  <arg name="scenario" default="$(find friction_walk)/scenarios/lab_cloth.yaml" doc="scenario YAML file"/>
  <arg name="model" default="$(find friction_walk)/models/segnet_default.pt" doc="SegNet checkpoint"/>
  <arg name="input_width" default="0" doc="SegNet input width [px]; 0 = the model's training size"/>
  <arg name="input_height" default="0" doc="SegNet input height [px]; 0 = the model's training size"/>
  <arg name="planner" default="friction" doc="friction or blind"/>
  <arg name="camera_rate" default="2.0" doc="camera frame rate [Hz]"/>
  <arg name="image_width" default="512" doc="camera image width [px]"/>
  <arg name="image_height" default="272" doc="camera image height [px]"/>
  <arg name="rviz" default="false" doc="start rviz"/>
  <arg name="perception" default="segnet" doc="segnet (the camera image) or ground-truth (the sim's true labels: checks the chain apart from SegNet)"/>
  <arg name="ground_truth_probabilities" default="true" doc="perception:=ground-truth: publish one-hot class probabilities, so the map and the planner read soles by the mixture rule, as from SegNet (false: quantiles alone, the minimum rule; README, 'Friction that improves with experience')"/>
  <arg name="sole_friction" default="" doc="mixture or minimum: the friction under a sole (planning.launch; empty = config/planner.yaml)"/>
  <arg name="friction_closing" default="" doc="[m] sole_friction minimum only: closing of the friction quantiles before the minimum under a sole (planning.launch; empty = config/planner.yaml)"/>
  <arg name="failed_plan_dir" default="" doc="folder where the footstep planner writes each failed plan's map and request, for `friction_walk replan` ('' = off; planning.launch)"/>
  <arg name="zero_veto" default="$(eval '0.5' if perception == 'ground-truth' else '')" doc="sole_friction mixture: the zero-friction probability from which a point forbids any sole over it (planning.launch; empty = config/planner.yaml, 1.0). Ground truth's labels are certain, so a map voxel that is mostly cloth (one that straddles a border) is cloth: 0.5 there"/>
  <arg name="zero_border" default="$(eval '0.03' if perception == 'segnet' else '')" doc="sole_friction mixture: [m] regions the map reads as zero-friction grown by this veto soles too (planning.launch; empty = config/planner.yaml, 0: off). A segmentation blurs a cloth's border to soft probabilities, so with SegNet 0.03 (planning/zero_border.py SEGMENTATION_ZERO_BORDER); ground truth's borders are sharp"/>
  <arg name="map_policy" default="$(eval 'lowest' if perception == 'ground-truth' else '')" doc="how the planner's map makes a voxel of the views that saw it (planning.launch; empty = fuse). Ground truth's labels are certain and a change in them is real: there the lowest observation wins, as it does for clouds without class probabilities (ground_truth_probabilities false), so a dropped towel is in the map the moment it is seen; pooling views is for a segmentation's noise, and pooled, a towel filled in over several views"/>
  <arg name="max_attempts" default="3" doc="head scan + plan attempts before the mission gives up"/>
  <arg name="replan" default="false" doc="replan while walking (receding horizon, issue 22: the mission replans at each seam on the newest map)"/>
  <arg name="horizon_steps" default="1" doc="with replan: footsteps executed from a plan before the next takes over"/>
  <arg name="map_change_views" default="0" doc="under map_policy fuse, consecutive views that must contradict a voxel's fused class probabilities, agreeing with each other, to replace them (planning.launch; 0 = off)"/>
  <arg name="map_check" default="true" doc="with replan: after each new map the mission has the planner judge the steps the running plan has yet to take, and replans (or halts) before one that no longer holds (planning/plan_check.py). It acts on nothing a later seam replan would not read from the same map, only sooner. Measured on the towel walk since the 1 s lead: with ground truth's map (lowest) 5 of 5, with the views pooled (fuse, one-hot rows) 3 of 3, and 4 of 4 with map_change_views 2 (README, Walking with eyes open)"/>
  <arg name="force_alarm" default="0.95" doc="with replan: a loaded sole whose held force ratio reaches this share of the Q its plan counted on halts the robot (0: off)"/>
  <arg name="slip_limit" default="0.005" doc="[m] with replan: a loaded sole sliding this far since its touch-down makes the mission replan from the next double support"/>
  <arg name="use_mesh" default="true" doc="the whole-body planner's collision environment includes the mesh of the friction cloud (planning.launch)"/>
  <arg name="friction_memory" default="" doc="friction memory file the planner believes and the executed footsteps teach (planning.launch; '' = none)"/>

  <include file="$(find friction_walk)/launch_scripts/sim.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="camera_rate" value="$(arg camera_rate)"/>
    <arg name="image_width" value="$(arg image_width)"/>
    <arg name="image_height" value="$(arg image_height)"/>
    <arg name="publish_right" value="false"/>
    <arg name="use_sim_time" value="true"/>
  </include>
  <include if="$(eval perception == 'segnet')" file="$(find friction_walk)/launch_scripts/perception.launch">
    <arg name="model" value="$(arg model)"/>
    <arg name="input_width" value="$(arg input_width)"/>
    <arg name="input_height" value="$(arg input_height)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <group if="$(eval perception == 'ground-truth')">
    <node pkg="friction_walk" type="ground_truth_perception_node" name="ground_truth_perception" output="screen">
      <param name="probabilities" value="$(arg ground_truth_probabilities)"/>
    </node>
    <include file="$(find friction_walk)/launch_scripts/mesh.launch"/>
  </group>
  <include file="$(find friction_walk)/launch_scripts/planning.launch">
    <arg name="planner" value="$(arg planner)"/>
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="sole_friction" value="$(arg sole_friction)"/>
    <arg name="friction_closing" value="$(arg friction_closing)"/>
    <arg name="zero_veto" value="$(arg zero_veto)"/>
    <arg name="zero_border" value="$(arg zero_border)"/>
    <arg name="map_policy" value="$(arg map_policy)"/>
    <arg name="map_change_views" value="$(arg map_change_views)"/>
    <arg name="friction_memory" value="$(arg friction_memory)"/>
    <arg name="failed_plan_dir" value="$(arg failed_plan_dir)"/>
    <arg name="use_mesh" value="$(arg use_mesh)"/>
    <arg name="look_ahead" value="$(arg replan)"/>
  </include>
  <node pkg="friction_walk" type="mission_node" name="mission" output="screen">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="max_attempts" value="$(arg max_attempts)"/>
    <param name="replan" value="$(arg replan)"/>
    <param name="horizon_steps" value="$(arg horizon_steps)"/>
    <param name="map_check" value="$(arg map_check)"/>
    <param name="force_alarm" value="$(arg force_alarm)"/>
    <param name="slip_limit" value="$(arg slip_limit)"/>
  </node>
</launch>
