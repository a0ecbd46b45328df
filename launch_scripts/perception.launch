<launch>
  <!-- Off the network: roscpp nodes (rosout, the mesh node) listen on every interface. To keep the
       graph to this machine, start it as  tools/confined.sh roslaunch friction_walk ...  (a network
       namespace with only loopback), or firewall the ROS ports (README: "Who can reach the graph"). -->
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
  <!-- inputs (README "Replaying your own bags"): the multisense_ros driver's names by default -->
  <arg name="camera" default="/multisense" doc="namespace of the stereo head's topics"/>
  <arg name="color_topic" default="$(arg camera)/left/image_rect_color" doc="rectified colour (its /compressed is read too)"/>
  <arg name="camera_info_topic" default="$(arg camera)/left/camera_info" doc="the colour camera's intrinsics"/>
  <arg name="depth_topic" default="$(arg camera)/depth" doc="depth, 32FC1 [m]"/>
  <arg name="openni_depth_topic" default="$(arg camera)/openni_depth" doc="depth, 16UC1 [mm]"/>
  <arg name="disparity_topic" default="$(arg camera)/left/disparity" doc="disparity, mono16 [1/16 px]"/>
  <arg name="disparity_image_topic" default="$(arg camera)/left/disparity_image" doc="stereo_msgs/DisparityImage"/>
  <arg name="right_camera_info_topic" default="$(arg camera)/right/camera_info" doc="the right camera's info (the baseline of a mono16 disparity)"/>
  <arg name="depth_source" default="auto" doc="auto (per image, the first of depth, openni_depth, disparity_image, disparity with its stamp), or one of them"/>
  <arg name="image_transport" default="auto" doc="auto (raw while it arrives, else compressed), raw or compressed"/>
  <arg name="baseline" default="0.0" doc="[m] stereo baseline for a mono16 disparity; 0 = from the right camera_info"/>
  <arg name="max_stamp_difference" default="0.02" doc="[s] colour, depth and camera_info pair within this"/>

  <node pkg="friction_walk" type="perception_node" name="perception" output="screen">
    <param name="model" value="$(arg model)"/>
    <param name="eta" value="$(arg eta)"/>
    <param name="input_width" value="$(arg input_width)"/>
    <param name="input_height" value="$(arg input_height)"/>
    <param name="device" value="$(arg device)"/>
    <param name="bf16" value="$(arg bf16)"/>
    <param name="flip_average" value="$(arg flip_average)"/>
    <param name="workers" value="$(arg workers)"/>
    <param name="depth_source" value="$(arg depth_source)"/>
    <param name="image_transport" value="$(arg image_transport)"/>
    <param name="baseline" value="$(arg baseline)"/>
    <param name="max_stamp_difference" value="$(arg max_stamp_difference)"/>
    <remap from="/multisense/left/image_rect_color" to="$(arg color_topic)"/>
    <remap from="/multisense/left/image_rect_color/compressed" to="$(arg color_topic)/compressed"/>
    <remap from="/multisense/left/image_rect_color/camera_info" to="$(arg color_topic)/camera_info"/>
    <remap from="/multisense/left/camera_info" to="$(arg camera_info_topic)"/>
    <remap from="/multisense/right/camera_info" to="$(arg right_camera_info_topic)"/>
    <remap from="/multisense/depth" to="$(arg depth_topic)"/>
    <remap from="/multisense/openni_depth" to="$(arg openni_depth_topic)"/>
    <remap from="/multisense/left/disparity" to="$(arg disparity_topic)"/>
    <remap from="/multisense/left/disparity_image" to="$(arg disparity_image_topic)"/>
  </node>
  <include file="$(find friction_walk)/launch_scripts/mesh.launch"/>
  <!-- operator corrections drawn with rviz's Publish Point tool (ros/correction_tool_node.py) -->
  <node if="$(arg rviz)" pkg="friction_walk" type="correction_tool_node" name="correction_tool" output="screen"/>
  <!-- respawn: rviz on software OpenGL (a headless or remote display) now and then crashes while it
       creates its GL context; roslaunch starts it again -->
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find friction_walk)/config/friction.rviz"
        respawn="true" respawn_delay="2"/>
</launch>
