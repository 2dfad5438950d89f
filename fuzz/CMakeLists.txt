# libFuzzer targets; configure with CMAKE_CXX_COMPILER=clang++ and GESTALT_BUILD_FUZZERS=ON.
# Each parser a user can hand a file or a message to has one (docs/robustness.md, Hostile input).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GESTALT_BUILD_FUZZERS needs clang++ (libFuzzer)")
endif()
function(gestalt_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -g)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()
gestalt_fuzzer(fuzz_pcd gestalt)
gestalt_fuzzer(fuzz_svm_model gestalt)
gestalt_fuzzer(fuzz_camera gestalt)
gestalt_fuzzer(fuzz_model_folder gestalt)
gestalt_fuzzer(fuzz_pointcloud2 gestalt)
if(GESTALT_HAVE_OPENCV)
  gestalt_fuzzer(fuzz_rgbd_png gestalt::opencv)
endif()

# The seed corpora are generated (no data files are committed): every PCD encoding, small
# clouds, SVM models, a model folder, PointCloud2 messages and, with OpenCV, RGB-D pairs.
add_executable(fuzz_seeds make_seeds.cpp)
target_link_libraries(fuzz_seeds PRIVATE gestalt $<$<BOOL:${GESTALT_HAVE_OPENCV}>:gestalt::opencv>)
