<launch>
  <!-- Planning: the footstep planner service on /friction/cloud and the whole-body planner that
       turns each /footstep_plan into /whole_body_trajectory. -->
  <arg name="planner" default="friction" doc="friction (chance-constrained) or blind (assumes high friction)"/>
  <arg name="time_budget" default="60.0" doc="footstep planning time budget [s]"/>
  <arg name="frame_id" default="map" doc="frame the footsteps are planned in"/>
  <arg name="scenario" default="" doc="scenario YAML whose obstacles join the whole-body collision environment ('' = floor only)"/>
  <arg name="use_mesh" default="true" doc="the whole-body collision environment includes the newest /friction/mesh (tf into frame_id)"/>
  <node pkg="friction_walk" type="footstep_planner_node" name="footstep_planner" output="screen">
    <param name="planner" value="$(arg planner)"/>
    <param name="time_budget" value="$(arg time_budget)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
  </node>
  <node pkg="friction_walk" type="wholebody_node" name="wholebody_planner" output="screen">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="use_mesh" value="$(arg use_mesh)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
  </node>
</launch>
