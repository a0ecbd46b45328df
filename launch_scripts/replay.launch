<launch>
  <!-- Replay a recorded bag (rosbag_fixtures/ or your own Multisense bag) into perception and the
       mesh node, on the bag's clock. The camera's pose comes from the bag's /tf and /tf_static. -->
  <arg name="bag" default="$(find friction_walk)/rosbag_fixtures/lab_cloth.bag" doc="bag file to play"/>
  <arg name="rate" default="1.0" doc="playback rate factor"/>
  <arg name="loop" default="false" doc="play the bag in a loop"/>
  <arg name="delay" default="3.0" doc="wait this long [s] before playing (nodes start up)"/>
  <arg name="pause" default="false"
       doc="start paused; resume with: rosservice call /player/pause_playback false"/>
  <arg name="rviz" default="false" doc="also start rviz"/>
  <arg name="model" default="$(find friction_walk)/models/segnet_default.pt" doc="SegNet checkpoint"/>
  <!-- the bag's topic names (perception.launch): the multisense_ros driver's by default -->
  <arg name="camera" default="/multisense" doc="namespace of the stereo head's topics"/>
  <arg name="color_topic" default="$(arg camera)/left/image_rect_color" doc="rectified colour (raw or /compressed)"/>
  <arg name="camera_info_topic" default="$(arg camera)/left/camera_info" doc="the colour camera's intrinsics"/>
  <arg name="depth_topic" default="$(arg camera)/depth" doc="depth, 32FC1 [m]"/>
  <arg name="openni_depth_topic" default="$(arg camera)/openni_depth" doc="depth, 16UC1 [mm]"/>
  <arg name="disparity_topic" default="$(arg camera)/left/disparity" doc="disparity, mono16 [1/16 px]"/>
  <arg name="disparity_image_topic" default="$(arg camera)/left/disparity_image" doc="stereo_msgs/DisparityImage"/>
  <arg name="right_camera_info_topic" default="$(arg camera)/right/camera_info" doc="the right camera's info"/>
  <arg name="depth_source" default="auto" doc="auto or depth, openni_depth, disparity_image, disparity"/>
  <arg name="baseline" default="0.0" doc="[m] for a mono16 disparity without a right camera_info"/>

  <arg name="loop_flag" value="--loop" if="$(arg loop)"/>
  <arg name="loop_flag" value="" unless="$(arg loop)"/>
  <arg name="pause_flag" value="--pause" if="$(arg pause)"/>
  <arg name="pause_flag" value="" unless="$(arg pause)"/>

  <param name="use_sim_time" value="true"/>
  <param name="robot_description" textfile="$(find friction_walk)/urdf/wabian2.urdf"/>
  <node pkg="rosbag" type="play" name="player" output="screen"
        args="--clock $(arg loop_flag) $(arg pause_flag) --delay=$(arg delay) --rate=$(arg rate) $(arg bag)"/>
  <include file="$(find friction_walk)/launch_scripts/perception.launch">
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="camera" value="$(arg camera)"/>
    <arg name="color_topic" value="$(arg color_topic)"/>
    <arg name="camera_info_topic" value="$(arg camera_info_topic)"/>
    <arg name="depth_topic" value="$(arg depth_topic)"/>
    <arg name="openni_depth_topic" value="$(arg openni_depth_topic)"/>
    <arg name="disparity_topic" value="$(arg disparity_topic)"/>
    <arg name="disparity_image_topic" value="$(arg disparity_image_topic)"/>
    <arg name="right_camera_info_topic" value="$(arg right_camera_info_topic)"/>
    <arg name="depth_source" value="$(arg depth_source)"/>
    <arg name="baseline" value="$(arg baseline)"/>
  </include>
</launch>
