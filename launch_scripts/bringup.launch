<launch>
  <!-- Everything: the PyBullet robot in a scenario -> perception (SegNet, friction cloud) -> mesh ->
       footstep and whole-body planning -> execution in the simulator. The goal is the scenario's,
       ~goal of the mission node, or a stance sent on /mission/goal. -->
  <arg name="scenario" default="$(find friction_walk)/scenarios/lab_cloth.yaml" doc="scenario YAML file"/>
  <arg name="model" default="$(find friction_walk)/models/segnet_default.pt" doc="SegNet checkpoint"/>
  <arg name="planner" default="friction" doc="friction or blind"/>
  <arg name="camera_rate" default="2.0" doc="camera frame rate [Hz]"/>
  <arg name="image_width" default="512" doc="camera image width [px]"/>
  <arg name="image_height" default="272" doc="camera image height [px]"/>
  <arg name="rviz" default="false" doc="start rviz"/>

  <include file="$(find friction_walk)/launch_scripts/sim.launch">
    <arg name="scenario" value="$(arg scenario)"/>
    <arg name="camera_rate" value="$(arg camera_rate)"/>
    <arg name="image_width" value="$(arg image_width)"/>
    <arg name="image_height" value="$(arg image_height)"/>
    <arg name="publish_right" value="false"/>
    <arg name="use_sim_time" value="true"/>
  </include>
  <include file="$(find friction_walk)/launch_scripts/perception.launch">
    <arg name="model" value="$(arg model)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <include file="$(find friction_walk)/launch_scripts/planning.launch">
    <arg name="planner" value="$(arg planner)"/>
    <arg name="scenario" value="$(arg scenario)"/>
  </include>
  <node pkg="friction_walk" type="mission_node" name="mission" output="screen">
    <param name="scenario" value="$(arg scenario)"/>
  </node>
</launch>
