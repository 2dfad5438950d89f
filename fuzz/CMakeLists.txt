# libFuzzer targets; configure with CMAKE_CXX_COMPILER=clang++ and GESTALT_BUILD_FUZZERS=ON.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GESTALT_BUILD_FUZZERS needs clang++ (libFuzzer)")
endif()
add_executable(fuzz_pcd fuzz_pcd.cpp)
target_link_libraries(fuzz_pcd PRIVATE gestalt)
target_compile_options(fuzz_pcd PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_pcd PRIVATE -fsanitize=fuzzer,address,undefined)

add_executable(fuzz_svm_model fuzz_svm_model.cpp)
target_link_libraries(fuzz_svm_model PRIVATE gestalt)
target_compile_options(fuzz_svm_model PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_svm_model PRIVATE -fsanitize=fuzzer,address,undefined)

add_executable(fuzz_camera fuzz_camera.cpp)
target_link_libraries(fuzz_camera PRIVATE gestalt)
target_compile_options(fuzz_camera PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_camera PRIVATE -fsanitize=fuzzer,address,undefined)

# The seed corpus is generated (no data files are committed): every encoding, small clouds.
add_executable(fuzz_pcd_seeds make_pcd_seeds.cpp)
target_link_libraries(fuzz_pcd_seeds PRIVATE gestalt)
