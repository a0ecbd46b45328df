<launch>
  <!-- Load the humanoid's URDF as /robot_description and publish its standing joint states. -->
  <arg name="model" default="$(find friction_walk)/urdf/wabian2.urdf" doc="robot URDF file"/>
  <arg name="rate" default="50.0" doc="joint state publishing rate [Hz]"/>

  <param name="robot_description" textfile="$(arg model)"/>
  <node pkg="friction_walk" type="standing_state_node" name="standing_state" output="screen" required="true">
    <param name="rate" value="$(arg rate)"/>
  </node>
</launch>
