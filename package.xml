<?xml version="1.0"?>
<package format="3">
  <name>friction_walk</name>
  <version>0.1.0</version>
  <description>
    Biped locomotion on slippery terrain: material recognition CNNs give per-pixel friction
    distributions, a chance-constrained footstep planner and a whole-body optimizer plan on them
    (Brandão et al., "Material Recognition CNNs and Hierarchical Planning for Biped Robot
    Locomotion on Slippery Terrain"). PyBullet stands in for the robot.
  </description>
  <maintainer email="friction_walk@example.org">friction_walk developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>rospy</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>stereo_msgs</depend>
  <depend>trajectory_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>pcl_msgs</depend>
  <depend>pcl_conversions</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>message_filters</depend>

  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>rviz</exec_depend>
  <test_depend>rostest</test_depend>
  <exec_depend>std_srvs</exec_depend>
</package>
