<launch>
  <!-- The PyBullet robot (WABIAN-2 class) in a scenario's lab: physics, Multisense-style head
       camera topics, /joint_states, /tf, /clock; executes /whole_body_trajectory. -->
  <arg name="scenario" default="$(find friction_walk)/scenarios/lab_cloth.yaml" doc="scenario YAML file"/>
  <arg name="camera_rate" default="2.0" doc="camera frame rate [Hz]"/>
  <arg name="image_width" default="0" doc="camera image width [px]; 0 = config/world.yaml (1024)"/>
  <arg name="image_height" default="0" doc="camera image height [px]; 0 = config/world.yaml (544)"/>
  <arg name="publish_right" default="true" doc="also render and publish the right camera"/>
  <arg name="real_time_factor" default="1.0" doc="sim time per wall time; 0 = as fast as possible"/>
  <arg name="use_sim_time" default="false" doc="let the other nodes follow this node's /clock"/>

  <param name="use_sim_time" value="$(arg use_sim_time)"/>
  <param name="robot_description" textfile="$(find friction_walk)/urdf/wabian2.urdf"/>
  <node pkg="friction_walk" type="sim_node" name="sim" output="screen" required="true">
    <param name="scenario" value="$(arg scenario)"/>
    <param name="camera_rate" value="$(arg camera_rate)"/>
    <param name="image_width" value="$(arg image_width)"/>
    <param name="image_height" value="$(arg image_height)"/>
    <param name="publish_right" value="$(arg publish_right)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
  </node>
</launch>
