# The numbered examples, in the order docs/extending.md and the README introduce them; each one
# builds against the core alone and has a smoke test (tests/CMakeLists.txt, example.NN_*).
foreach(ex 01_segment_frame 02_custom_relation 03_custom_clusterer 04_train_and_evaluate 05_anytime_shapes 06_long_running_loop
           07_custom_classifier 08_custom_partitioner)
  add_executable(example_${ex} ${ex}.cpp)
  target_link_libraries(example_${ex} PRIVATE gestalt gestalt_warnings)
  target_compile_definitions(example_${ex} PRIVATE GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# PCL in and out (examples/pcl_segment.cpp), when PCL is found (GESTALT_WITH_PCL).
if(GESTALT_HAVE_PCL)
  add_executable(example_pcl_segment pcl_segment.cpp)
  target_link_libraries(example_pcl_segment PRIVATE gestalt gestalt_warnings ${PCL_LIBRARIES})
  target_include_directories(example_pcl_segment SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(example_pcl_segment PRIVATE GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# A ROS 1 node (examples/ros_segment_node.cpp), when roscpp and visualization_msgs are found
# (Debian: libroscpp-dev, libvisualization-msgs-dev). gestalt never needs them.
find_path(GESTALT_ROSCPP_INCLUDE_DIR ros/ros.h)
find_path(GESTALT_VISUALIZATION_MSGS_INCLUDE_DIR visualization_msgs/MarkerArray.h)
foreach(lib roscpp rosconsole roscpp_serialization rostime cpp_common)
  find_library(GESTALT_ROS_${lib}_LIBRARY ${lib})
  list(APPEND _ros_libs ${GESTALT_ROS_${lib}_LIBRARY})
endforeach()
if(GESTALT_ROSCPP_INCLUDE_DIR AND GESTALT_VISUALIZATION_MSGS_INCLUDE_DIR AND GESTALT_ROS_roscpp_LIBRARY AND GESTALT_ROS_rosconsole_LIBRARY
   AND GESTALT_ROS_roscpp_serialization_LIBRARY AND GESTALT_ROS_rostime_LIBRARY AND GESTALT_ROS_cpp_common_LIBRARY)
  add_executable(example_ros_segment_node ros_segment_node.cpp)
  target_link_libraries(example_ros_segment_node PRIVATE gestalt gestalt_warnings ${_ros_libs})
  target_compile_definitions(example_ros_segment_node PRIVATE GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  message(STATUS "gestalt: ROS 1 example node ON")
else()
  message(STATUS "gestalt: ROS 1 example node OFF (needs libroscpp-dev and libvisualization-msgs-dev)")
endif()
