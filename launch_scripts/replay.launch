<launch>
  <!-- Replay a recorded bag (rosbag_fixtures/ or your own Multisense bag) into perception and the
       mesh node, on the bag's clock. -->
  <arg name="bag" default="$(find friction_walk)/rosbag_fixtures/lab_cloth.bag" doc="bag file to play"/>
  <arg name="rate" default="1.0" doc="playback rate factor"/>
  <arg name="loop" default="false" doc="play the bag in a loop"/>
  <arg name="delay" default="3.0" doc="wait this long [s] before playing (nodes start up)"/>
  <arg name="pause" default="false"
       doc="start paused; resume with: rosservice call /player/pause_playback false"/>
  <arg name="rviz" default="false" doc="also start rviz"/>
  <arg name="model" default="$(find friction_walk)/models/segnet_default.pt" doc="SegNet checkpoint"/>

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
  </include>
</launch>
