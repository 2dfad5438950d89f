cmake_minimum_required(VERSION 3.16)
# C is enabled because PCL's VTK dependency (optional benchmark peer) looks for MPI's C target.
project(gestalt VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Perceptual grouping of unknown objects in RGB-D images (BSD-3-Clause)")

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(GESTALT_MASTER_PROJECT ON)
else()
  set(GESTALT_MASTER_PROJECT OFF)
endif()

option(GESTALT_BUILD_TESTS "Build gestalt's tests" ${GESTALT_MASTER_PROJECT})
option(GESTALT_BUILD_EXAMPLES "Build gestalt's examples" ${GESTALT_MASTER_PROJECT})
option(GESTALT_BUILD_TOOLS "Build the gestalt command-line tool" ${GESTALT_MASTER_PROJECT})
option(GESTALT_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ${GESTALT_MASTER_PROJECT})
option(GESTALT_BUILD_FUZZERS "Build libFuzzer targets (needs clang++)" OFF)
option(GESTALT_WARNINGS_AS_ERRORS "Treat warnings as errors in gestalt's own targets" OFF)
option(GESTALT_UNITY_TESTS "Build the test suite as unity batches (CMAKE_UNITY_BUILD_BATCH_SIZE sources each, default 8) whatever CMAKE_UNITY_BUILD says" OFF)
set(GESTALT_WITH_PYTHON AUTO CACHE STRING "Build the Python module (pybind11 + numpy): ON, OFF or AUTO (when pybind11 is found)")
set(GESTALT_SANITIZE OFF CACHE STRING "Sanitizers for tests and tools: OFF, ON (-fsanitize=address,undefined) or thread (-fsanitize=thread)")
set(GESTALT_WITH_OPENCV AUTO CACHE STRING "Build the OpenCV adapters: AUTO, ON or OFF")
set_property(CACHE GESTALT_WITH_OPENCV PROPERTY STRINGS AUTO ON OFF)
set(GESTALT_WITH_PCL AUTO CACHE STRING "PCL adapter tests and example (gestalt/pcl/), PCL peers in benchmarks: AUTO, ON or OFF")
set(GESTALT_WITH_LIBSVM AUTO CACHE STRING "Build libsvm cross-checks/peers: AUTO, ON or OFF")

if(GESTALT_MASTER_PROJECT AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
# kd-trees over the surfaces' contours at the assembly level (assembly/contours.hpp).
find_package(nanoflann REQUIRED)

# ---- the library: header-only, Eigen is its only required dependency ----
add_library(gestalt INTERFACE)
add_library(gestalt::gestalt ALIAS gestalt)
target_include_directories(gestalt INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(gestalt INTERFACE cxx_std_17)
target_link_libraries(gestalt INTERFACE Eigen3::Eigen nanoflann::nanoflann Threads::Threads)

# ---- OpenCV adapters (optional) ----
set(GESTALT_HAVE_OPENCV OFF)
if(NOT GESTALT_WITH_OPENCV STREQUAL "OFF")
  if(GESTALT_WITH_OPENCV STREQUAL "ON")
    find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  else()
    find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
  endif()
  if(OpenCV_FOUND)
    set(GESTALT_HAVE_OPENCV ON)
    add_library(gestalt_opencv INTERFACE)
    add_library(gestalt::opencv ALIAS gestalt_opencv)
    target_link_libraries(gestalt_opencv INTERFACE gestalt ${OpenCV_LIBS})
    target_include_directories(gestalt_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
    target_compile_definitions(gestalt_opencv INTERFACE GESTALT_HAVE_OPENCV=1)
  endif()
endif()
message(STATUS "gestalt: OpenCV adapters ${GESTALT_HAVE_OPENCV}")

# ---- PCL (optional): gestalt/pcl/cloud.hpp needs only PCL's headers; the adapter's tests and
# example load PCD files with pcl::io, and the benchmarks' peers use PCL's features and
# segmentation modules. The library itself never needs PCL. ----
set(GESTALT_HAVE_PCL OFF)
if(NOT GESTALT_WITH_PCL STREQUAL "OFF" AND (GESTALT_BUILD_TESTS OR GESTALT_BUILD_EXAMPLES OR GESTALT_BUILD_BENCHMARKS))
  if(GESTALT_WITH_PCL STREQUAL "ON")
    find_package(PCL REQUIRED COMPONENTS common io features segmentation)
  else()
    find_package(PCL QUIET COMPONENTS common io features segmentation)
  endif()
  if(PCL_FOUND)
    set(GESTALT_HAVE_PCL ON)
  endif()
endif()
message(STATUS "gestalt: PCL adapter tests, example and benchmark peers ${GESTALT_HAVE_PCL}")

# ---- warnings for our own targets (never propagated to users) ----
add_library(gestalt_warnings INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(gestalt_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion)
  if(GESTALT_WARNINGS_AS_ERRORS)
    target_compile_options(gestalt_warnings INTERFACE -Werror)
  endif()
  if(GESTALT_SANITIZE STREQUAL "thread")
    target_compile_options(gestalt_warnings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
    target_link_options(gestalt_warnings INTERFACE -fsanitize=thread)
  elseif(GESTALT_SANITIZE)
    target_compile_options(gestalt_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(gestalt_warnings INTERFACE -fsanitize=address,undefined)
  endif()
endif()

if(GESTALT_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
# ---- Python module (optional) ----
set(GESTALT_HAVE_PYTHON OFF)
if(NOT GESTALT_WITH_PYTHON STREQUAL "OFF")
  if(GESTALT_WITH_PYTHON STREQUAL "ON")
    find_package(pybind11 CONFIG REQUIRED)
  else()
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(pybind11_FOUND)
    set(GESTALT_HAVE_PYTHON ON)
    add_subdirectory(tools/python)
  endif()
endif()
if(GESTALT_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(GESTALT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GESTALT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(GESTALT_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# ---- install and package config ----
include(CMakePackageConfigHelpers)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The committed model (trained on mOSD learn): PREFIX/share/gestalt/models/structural; the
# package config names it gestalt_MODEL_DIR. The licence goes with the package.
set(GESTALT_INSTALL_MODELDIR ${CMAKE_INSTALL_DATADIR}/gestalt/models)
install(DIRECTORY models/ DESTINATION ${GESTALT_INSTALL_MODELDIR})
install(FILES LICENSE README.md CHANGELOG.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(TARGETS gestalt EXPORT gestaltTargets)
set(_gestalt_cmake_dir ${CMAKE_INSTALL_DATADIR}/cmake/gestalt)
install(EXPORT gestaltTargets NAMESPACE gestalt:: DESTINATION ${_gestalt_cmake_dir})
configure_package_config_file(cmake/gestalt-config.cmake.in
  ${PROJECT_BINARY_DIR}/gestalt-config.cmake INSTALL_DESTINATION ${_gestalt_cmake_dir} PATH_VARS GESTALT_INSTALL_MODELDIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/gestalt-config-version.cmake
  COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/gestalt-config.cmake ${PROJECT_BINARY_DIR}/gestalt-config-version.cmake
  DESTINATION ${_gestalt_cmake_dir})
