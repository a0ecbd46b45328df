<launch>
  <!-- Friction perception: SegNet + friction quantiles -> /friction/* images and the friction cloud,
       the C++ mesh node on that cloud, and optionally rviz. Input: the Multisense topics. -->
  <arg name="model" default="$(find friction_walk)/models/segnet_default.pt" doc="SegNet checkpoint (.pt)"/>
  <arg name="eta" default="0.95" doc="chance-constraint level; the friction quantile is Q_(1-eta)"/>
  <arg name="input_width" default="0" doc="SegNet input width [px]; 0 = the model's training size"/>
  <arg name="input_height" default="0" doc="SegNet input height [px]; 0 = the model's training size"/>
  <arg name="device" default="cpu" doc="torch device: cpu or cuda[:N]"/>
  <arg name="bf16" default="false" doc="bfloat16 inference (faster on CPUs with AMX)"/>
  <arg name="flip_average" default="true" doc="average SegNet over the image and its mirror (about 1 point more accurate, 2x the forward time)"/>
  <arg name="workers" default="2" doc="frames processed at once (each takes the newest frame; results go out in stamp order)"/>
  <arg name="rviz" default="false" doc="also start rviz with config/friction.rviz"/>

  <node pkg="friction_walk" type="perception_node" name="perception" output="screen">
    <param name="model" value="$(arg model)"/>
    <param name="eta" value="$(arg eta)"/>
    <param name="input_width" value="$(arg input_width)"/>
    <param name="input_height" value="$(arg input_height)"/>
    <param name="device" value="$(arg device)"/>
    <param name="bf16" value="$(arg bf16)"/>
    <param name="flip_average" value="$(arg flip_average)"/>
    <param name="workers" value="$(arg workers)"/>
  </node>
  <include file="$(find friction_walk)/launch_scripts/mesh.launch"/>
  <!-- respawn: rviz on software OpenGL (a headless or remote display) now and then crashes while it
       creates its GL context; roslaunch starts it again -->
  <!-- operator corrections drawn with rviz's Publish Point tool (ros/correction_tool_node.py) -->
  <node if="$(arg rviz)" pkg="friction_walk" type="correction_tool_node" name="correction_tool" output="screen"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find friction_walk)/config/friction.rviz"
        respawn="true" respawn_delay="2"/>
</launch>
