cmake_minimum_required(VERSION 3.10)
project(friction_walk)

find_package(catkin REQUIRED COMPONENTS
  roscpp rospy std_msgs geometry_msgs sensor_msgs stereo_msgs trajectory_msgs
  visualization_msgs pcl_msgs message_generation)

# The Python library (src/friction_walk) must be set up before messages are generated.
catkin_python_setup()

add_message_files(DIRECTORY msg FILES FootstepStance.msg FootstepPlan.msg ExecutionReport.msg)
add_service_files(DIRECTORY srv FILES PlanFootsteps.srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(CATKIN_DEPENDS message_runtime roscpp rospy std_msgs geometry_msgs sensor_msgs
  stereo_msgs trajectory_msgs visualization_msgs pcl_msgs)

include_directories(${catkin_INCLUDE_DIRS})

file(GLOB FRICTION_WALK_NODES ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*)
catkin_install_python(PROGRAMS ${FRICTION_WALK_NODES}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch_scripts urdf config
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
  USE_SOURCE_PERMISSIONS)
