# A downstream project using an installed gestalt through find_package(gestalt CONFIG).
cmake_minimum_required(VERSION 3.16)
project(gestalt_consumer CXX)
find_package(gestalt CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE gestalt::gestalt)
