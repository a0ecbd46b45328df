cmake_minimum_required(VERSION 3.10)
project(friction_walk)

find_package(catkin REQUIRED COMPONENTS
  roscpp rospy std_msgs geometry_msgs sensor_msgs stereo_msgs trajectory_msgs
  visualization_msgs pcl_msgs pcl_conversions message_generation)
find_package(PCL REQUIRED COMPONENTS common surface)
find_package(GTest REQUIRED)

# The Python library (src/friction_walk) must be set up before messages are generated.
catkin_python_setup()

add_message_files(DIRECTORY msg FILES FootstepStance.msg FootstepPlan.msg ExecutionReport.msg FrictionMapInfo.msg
  ContactObservation.msg ContactObservations.msg WalkSegment.msg SoleState.msg SoleStates.msg)
add_service_files(DIRECTORY srv FILES CheckFootsteps.srv PlanFootsteps.srv SetRegionMaterial.srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(CATKIN_DEPENDS message_runtime roscpp rospy std_msgs geometry_msgs sensor_msgs
  stereo_msgs trajectory_msgs visualization_msgs pcl_msgs)

include_directories(${catkin_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS})
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# The mesh library (no ROS), its messages, its node, their unit tests (run by `make test`) and
# the benchmark (`make bench`).
add_library(friction_mesh src/mesh/friction_mesh.cpp)
target_link_libraries(friction_mesh ${PCL_LIBRARIES})
add_library(friction_mesh_messages src/mesh/mesh_messages.cpp)
target_link_libraries(friction_mesh_messages friction_mesh ${catkin_LIBRARIES})
add_dependencies(friction_mesh_messages ${catkin_EXPORTED_TARGETS})
add_executable(friction_mesh_node src/mesh/friction_mesh_node.cpp)
target_link_libraries(friction_mesh_node friction_mesh_messages ${catkin_LIBRARIES} ${PCL_LIBRARIES})
add_dependencies(friction_mesh_node ${catkin_EXPORTED_TARGETS})
add_executable(test_friction_mesh test/mesh/test_friction_mesh.cpp)
target_link_libraries(test_friction_mesh friction_mesh GTest::gtest_main)
add_executable(test_mesh_messages test/mesh/test_mesh_messages.cpp)
target_link_libraries(test_mesh_messages friction_mesh_messages ${catkin_LIBRARIES} ${PCL_LIBRARIES} GTest::gtest_main)
add_executable(bench_friction_mesh bench/bench_friction_mesh.cpp)
target_link_libraries(bench_friction_mesh friction_mesh_messages ${catkin_LIBRARIES} ${PCL_LIBRARIES})

install(TARGETS friction_mesh friction_mesh_messages friction_mesh_node
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

file(GLOB FRICTION_WALK_NODES ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*)
catkin_install_python(PROGRAMS ${FRICTION_WALK_NODES}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch_scripts urdf config
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
  USE_SOURCE_PERMISSIONS)
