find_package(Catch2 2 REQUIRED)
include(Catch)

# Where the shared datasets live (../shared/data next to the checkout); tests that need them
# skip with a message when the folder is absent. GESTALT_DATA overrides at run time.
set(GESTALT_TEST_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder holding mOSD/, pcl-samples/, tum-sample/")

add_library(gestalt_catch_main OBJECT catch_main.cpp)
target_link_libraries(gestalt_catch_main PUBLIC Catch2::Catch2)

set(GESTALT_TEST_SOURCES
  core/test_frame.cpp
  core/test_intrinsics.cpp
  io/test_lzf.cpp
  io/test_pcd.cpp
  io/test_png.cpp
  synth/test_scene.cpp
)
set(GESTALT_EXTRA_TEST_SOURCES "" CACHE INTERNAL "")
# The ROS 1 message types (Debian's libsensor-msgs-dev) for tests/ros1; the library never needs them.
find_path(GESTALT_SENSOR_MSGS_INCLUDE_DIR sensor_msgs/PointCloud2.h)
message(STATUS "gestalt: tests against sensor_msgs (ROS 1) ${GESTALT_SENSOR_MSGS_INCLUDE_DIR}")
file(GLOB_RECURSE _more CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.cpp)
foreach(f ${_more})
  file(RELATIVE_PATH r ${CMAKE_CURRENT_SOURCE_DIR} ${f})
  if(NOT r IN_LIST GESTALT_TEST_SOURCES)
    if(r MATCHES "^opencv/" AND NOT GESTALT_HAVE_OPENCV)
      continue()
    endif()
    if(r MATCHES "^ros1/" AND NOT GESTALT_SENSOR_MSGS_INCLUDE_DIR)
      continue()
    endif()
    if(r MATCHES "^pcl/")
      continue()  # gestalt_pcl_tests, below
    endif()
    list(APPEND GESTALT_TEST_SOURCES ${r})
  endif()
endforeach()

add_executable(gestalt_tests ${GESTALT_TEST_SOURCES} $<TARGET_OBJECTS:gestalt_catch_main>)
# Unity builds (CMAKE_UNITY_BUILD=ON, or GESTALT_UNITY_TESTS for the tests alone: tools/test.sh
# builds every configuration so) batch the sources CMAKE_UNITY_BUILD_BATCH_SIZE (default 8) at a
# time, those that open gestalt::grouping2d with a using-directive only with each other: merged
# into one translation unit, that directive would make another source's unqualified names
# (detail::, Vec2) ambiguous. signal/test_allocations.cpp, with its replacement global operator
# new and delete, stays alone (merged, GCC 12 at -O2 warns of mismatched new/delete).
if(CMAKE_UNITY_BUILD OR GESTALT_UNITY_TESTS)
  set(_batch_size 8)
  if(CMAKE_UNITY_BUILD_BATCH_SIZE)
    set(_batch_size ${CMAKE_UNITY_BUILD_BATCH_SIZE})
  endif()
  set_target_properties(gestalt_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
  set(_count_g2d 0)
  set(_count_core 0)
  foreach(src ${GESTALT_TEST_SOURCES})
    if(src STREQUAL "signal/test_allocations.cpp")
      continue()
    endif()
    file(STRINGS ${src} _g2d REGEX "^using namespace (gestalt::)?grouping2d")
    set(kind core)
    if(_g2d)
      set(kind g2d)
    endif()
    math(EXPR _batch "${_count_${kind}} / ${_batch_size}")
    math(EXPR _count_${kind} "${_count_${kind}} + 1")
    set_source_files_properties(${src} PROPERTIES UNITY_GROUP ${kind}_${_batch})
  endforeach()
endif()
target_link_libraries(gestalt_tests PRIVATE gestalt gestalt_warnings Catch2::Catch2)
target_include_directories(gestalt_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
if(GESTALT_SENSOR_MSGS_INCLUDE_DIR AND NOT GESTALT_SENSOR_MSGS_INCLUDE_DIR STREQUAL "/usr/include")
  target_include_directories(gestalt_tests SYSTEM PRIVATE ${GESTALT_SENSOR_MSGS_INCLUDE_DIR})
endif()
target_compile_definitions(gestalt_tests PRIVATE GESTALT_TEST_DATA_DIR="${GESTALT_TEST_DATA_DIR}"
  GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GESTALT_CLI="$<TARGET_FILE:gestalt_cli>")
if(GESTALT_HAVE_OPENCV)
  target_link_libraries(gestalt_tests PRIVATE gestalt_opencv)
endif()
# The threading tests alone, for the ThreadSanitizer build of tools/test.sh (GESTALT_SANITIZE=thread),
# which needs nothing else; they are in gestalt_tests too, so no other build makes it by default.
add_executable(gestalt_thread_tests EXCLUDE_FROM_ALL threads/test_threads.cpp $<TARGET_OBJECTS:gestalt_catch_main>)
target_link_libraries(gestalt_thread_tests PRIVATE gestalt gestalt_warnings Catch2::Catch2)
target_include_directories(gestalt_thread_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(gestalt_thread_tests PRIVATE GESTALT_TEST_DATA_DIR="${GESTALT_TEST_DATA_DIR}" GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# libsvm is an optional cross-check peer (never used by the library).
if(NOT GESTALT_WITH_LIBSVM STREQUAL "OFF")
  find_path(LIBSVM_INCLUDE_DIR libsvm/svm.h)
  find_library(LIBSVM_LIBRARY svm)
  if(LIBSVM_INCLUDE_DIR AND LIBSVM_LIBRARY)
    target_compile_definitions(gestalt_tests PRIVATE GESTALT_TEST_WITH_LIBSVM=1)
    target_include_directories(gestalt_tests SYSTEM PRIVATE ${LIBSVM_INCLUDE_DIR})
    target_link_libraries(gestalt_tests PRIVATE ${LIBSVM_LIBRARY})
    message(STATUS "gestalt: libsvm cross-check tests ON")
  elseif(GESTALT_WITH_LIBSVM STREQUAL "ON")
    message(FATAL_ERROR "GESTALT_WITH_LIBSVM=ON but libsvm (libsvm-dev) was not found")
  endif()
endif()
# The heavy tests (tagged [dataset] or [slow]: whole dataset splits, training, segmenting many
# frames) are registered only where GESTALT_HEAVY_TESTS is ON; tools/test.sh runs them once, in
# its main configuration, and the sanitizer build runs the rest.
option(GESTALT_HEAVY_TESTS "Register the [dataset] and [slow] tests with ctest" ON)
set(_gestalt_test_spec "")
if(NOT GESTALT_HEAVY_TESTS)
  set(_gestalt_test_spec TEST_SPEC "~[dataset]~[slow]")
endif()
# --warn NoTests: a test whose name ctest cannot pass back to Catch2 (a ';' splits it) fails
# instead of passing with no test run.
catch_discover_tests(gestalt_tests ${_gestalt_test_spec} EXTRA_ARGS --warn NoTests PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")

# gestalt/pcl/ against real PCL types: a test program of its own, so that PCL's headers and
# libraries stay out of gestalt_tests (and out of the configurations that do not need them).
if(GESTALT_HAVE_PCL)
  file(GLOB _pcl_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pcl/test_*.cpp)
  add_executable(gestalt_pcl_tests ${_pcl_tests} $<TARGET_OBJECTS:gestalt_catch_main>)
  target_link_libraries(gestalt_pcl_tests PRIVATE gestalt gestalt_warnings Catch2::Catch2 ${PCL_LIBRARIES})
  target_include_directories(gestalt_pcl_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_include_directories(gestalt_pcl_tests SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(gestalt_pcl_tests PRIVATE GESTALT_TEST_DATA_DIR="${GESTALT_TEST_DATA_DIR}"
    GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  catch_discover_tests(gestalt_pcl_tests EXTRA_ARGS --warn NoTests TEST_PREFIX "pcl: " PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
endif()

# Misuse of a policy must fail to compile (the static_assert names the missing member).
file(GLOB _compile_fail CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/*.cpp)
foreach(src ${_compile_fail})
  get_filename_component(name ${src} NAME_WE)
  add_executable(compile_fail_${name} EXCLUDE_FROM_ALL ${src})
  target_link_libraries(compile_fail_${name} PRIVATE gestalt)
  add_test(NAME compile_fail.${name}
    COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target compile_fail_${name} --config $<CONFIG>)
  file(STRINGS ${src} _expect REGEX "^// expect: ")
  string(REPLACE "// expect: " "" _expect "${_expect}")
  set_tests_properties(compile_fail.${name} PROPERTIES WILL_FAIL OFF PASS_REGULAR_EXPRESSION "${_expect}")
endforeach()

# Smoke tests of the numbered examples (examples/CMakeLists.txt): each runs as a user would start
# it, on a learn scene or the synthetic ones, and must print its result. The dataset variants run
# when ../shared/data is there; the synthetic ones always.
set(_learn ${GESTALT_TEST_DATA_DIR}/mOSD/learn)
if(TARGET example_01_segment_frame)
  add_test(NAME example.01_segment_frame COMMAND example_01_segment_frame)
  set_tests_properties(example.01_segment_frame PROPERTIES PASS_REGULAR_EXPRESSION "[1-9][0-9]* objects \\(support plane found\\)")
  add_test(NAME example.02_custom_relation COMMAND example_02_custom_relation)
  set_tests_properties(example.02_custom_relation PROPERTIES PASS_REGULAR_EXPRESSION "structural \\+ normal angle +[0-9.]+ +[0-9.]+ +[0-9.]+")
  add_test(NAME example.03_custom_clusterer COMMAND example_03_custom_clusterer)
  set_tests_properties(example.03_custom_clusterer PROPERTIES PASS_REGULAR_EXPRESSION "BlockPlaneClusterer +[1-9][0-9]* surfaces, +[1-9][0-9]* objects")
  # The shapes example: at least one shape found and lifted (a 1000 ms budget: on 640 x 480
  # frames the result is complete by about 200 ms), then attention.
  add_test(NAME example.05_anytime_shapes COMMAND example_05_anytime_shapes "" 1000)
  set_tests_properties(example.05_anytime_shapes PROPERTIES PASS_REGULAR_EXPRESSION "centroid [-0-9.]+ [-0-9.]+ [-0-9.]+ m.*with attention on")
  add_test(NAME example.06_long_running_loop COMMAND example_06_long_running_loop 200)
  set_tests_properties(example.06_long_running_loop PROPERTIES PASS_REGULAR_EXPRESSION "200 frames, [1-9][0-9]* objects")
  add_test(NAME example.07_custom_classifier COMMAND example_07_custom_classifier)
  set_tests_properties(example.07_custom_classifier PROPERTIES PASS_REGULAR_EXPRESSION "k-NN +[0-9.]+ +[0-9.]+ +[0-9.]+")
  add_test(NAME example.08_custom_partitioner COMMAND example_08_custom_partitioner)
  set_tests_properties(example.08_custom_partitioner PROPERTIES PASS_REGULAR_EXPRESSION "hysteresis +[0-9.]+ +[0-9.]+ +[0-9.]+")
  if(EXISTS ${_learn}/learn30.pcd)
    # One leave-one-category-out fold on learn with eight training scenes, saved and reloaded.
    add_test(NAME example.04_train_and_evaluate COMMAND example_04_train_and_evaluate ${_learn} occluded 8 ${CMAKE_CURRENT_BINARY_DIR}/example_04_model)
    set_tests_properties(example.04_train_and_evaluate PROPERTIES PASS_REGULAR_EXPRESSION "held out occluded \\(8 scenes\\): P [0-9.]+")
  else()
    add_test(NAME example.04_train_and_evaluate COMMAND example_04_train_and_evaluate)
    set_tests_properties(example.04_train_and_evaluate PROPERTIES PASS_REGULAR_EXPRESSION "held out synthetic \\(5 scenes\\): P [0-9.]+")
  endif()
endif()

# The PCL example on the PCL sample cloud: the labelled cloud it saves is read back by gestalt.
if(TARGET example_pcl_segment AND EXISTS ${GESTALT_TEST_DATA_DIR}/pcl-samples/milk_cartoon_all_small_clorox.pcd)
  add_test(NAME example.pcl_segment COMMAND example_pcl_segment ${GESTALT_TEST_DATA_DIR}/pcl-samples/milk_cartoon_all_small_clorox.pcd
    ${CMAKE_CURRENT_BINARY_DIR}/pcl_segment_milk.pcd)
  set_tests_properties(example.pcl_segment PROPERTIES PASS_REGULAR_EXPRESSION "640x480 cloud, fx 525.0, ([1-9][0-9]*) objects in [0-9.]+ ms; [1-9][0-9]* labels")
endif()

# The ROS 1 node's callback on a learn frame, without a ROS master.
if(TARGET example_ros_segment_node AND EXISTS ${GESTALT_TEST_DATA_DIR}/mOSD/learn/learn30.pcd)
  add_test(NAME example.ros_segment_node COMMAND example_ros_segment_node --selftest ${GESTALT_TEST_DATA_DIR}/mOSD/learn/learn30.pcd)
  set_tests_properties(example.ros_segment_node PROPERTIES PASS_REGULAR_EXPRESSION "labelled cloud 640x480, 5 fields; [1-9][0-9]* object markers")
endif()

# The Python module's tests (pytest over BUILD/python), when the module is built and pytest and
# numpy import in its interpreter.
if(GESTALT_HAVE_PYTHON)
  execute_process(COMMAND ${PYTHON_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE _py_ok OUTPUT_QUIET ERROR_QUIET)
  if(_py_ok EQUAL 0)
    add_test(NAME python.module COMMAND ${PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(python.module PROPERTIES ENVIRONMENT
      "PYTHONPATH=${CMAKE_BINARY_DIR}/python;GESTALT_TEST_DATA_DIR=${GESTALT_TEST_DATA_DIR};GESTALT_CLI=$<TARGET_FILE:gestalt_cli>;OMP_NUM_THREADS=1")
    # The Open3D example on the TUM sample, when Open3D imports (python3-open3d).
    execute_process(COMMAND ${PYTHON_EXECUTABLE} -c "import open3d" RESULT_VARIABLE _o3d_ok OUTPUT_QUIET ERROR_QUIET)
    if(_o3d_ok EQUAL 0 AND EXISTS ${GESTALT_TEST_DATA_DIR}/tum-sample/TUM_depth.png)
      add_test(NAME example.open3d_segment COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/python/open3d_segment.py
        ${GESTALT_TEST_DATA_DIR}/tum-sample/TUM_color.png ${GESTALT_TEST_DATA_DIR}/tum-sample/TUM_depth.png ${CMAKE_CURRENT_BINARY_DIR}/open3d_segment.ply)
      set_tests_properties(example.open3d_segment PROPERTIES ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python"
        PASS_REGULAR_EXPRESSION "open3d_segment.ply: [0-9]+ points, [1-9][0-9]* objects coloured")
    endif()
  else()
    message(STATUS "gestalt: Python module tests OFF (pytest or numpy missing for ${PYTHON_EXECUTABLE})")
  endif()
endif()
