find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "gestalt: Google Benchmark not found, benchmarks skipped")
  return()
endif()

set(GESTALT_BENCH_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder with mOSD/ and pcl-samples/ for benchmarks")

# Peers measured in the same binary, so results read as ratios on a shared, noisy machine (PCL:
# found by the top-level CMakeLists.txt, GESTALT_WITH_PCL).
add_executable(bench_signal bench_signal.cpp)
target_link_libraries(bench_signal PRIVATE gestalt benchmark::benchmark)
target_compile_definitions(bench_signal PRIVATE GESTALT_BENCH_DATA_DIR="${GESTALT_BENCH_DATA_DIR}")
if(GESTALT_HAVE_PCL)
  target_compile_definitions(bench_signal PRIVATE GESTALT_BENCH_WITH_PCL=1)
  target_include_directories(bench_signal SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(bench_signal PRIVATE ${PCL_LIBRARIES})
endif()

add_executable(bench_svm bench_svm.cpp)
target_link_libraries(bench_svm PRIVATE gestalt benchmark::benchmark)
target_include_directories(bench_svm PRIVATE ${PROJECT_SOURCE_DIR}/tests)
if(NOT GESTALT_WITH_LIBSVM STREQUAL "OFF")
  find_path(GESTALT_LIBSVM_INCLUDE libsvm/svm.h)
  find_library(GESTALT_LIBSVM_LIB svm)
  if(GESTALT_LIBSVM_INCLUDE AND GESTALT_LIBSVM_LIB)
    target_compile_definitions(bench_svm PRIVATE GESTALT_BENCH_WITH_LIBSVM=1)
    target_include_directories(bench_svm SYSTEM PRIVATE ${GESTALT_LIBSVM_INCLUDE})
    target_link_libraries(bench_svm PRIVATE ${GESTALT_LIBSVM_LIB})
  endif()
endif()

add_executable(bench_pipeline bench_pipeline.cpp)
target_link_libraries(bench_pipeline PRIVATE gestalt benchmark::benchmark)
target_compile_definitions(bench_pipeline PRIVATE GESTALT_BENCH_DATA_DIR="${GESTALT_BENCH_DATA_DIR}" GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(GESTALT_HAVE_PCL)
  target_compile_definitions(bench_pipeline PRIVATE GESTALT_BENCH_WITH_PCL=1)
  target_include_directories(bench_pipeline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(bench_pipeline PRIVATE ${PCL_LIBRARIES})
  add_executable(lccp_eval lccp_eval.cpp)
  target_link_libraries(lccp_eval PRIVATE gestalt)
  target_include_directories(lccp_eval SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(lccp_eval PRIVATE ${PCL_LIBRARIES})
endif()

# The support rule's figures on a folder of frames (docs/tuning.md).
add_executable(support_survey support_survey.cpp)
target_link_libraries(support_survey PRIVATE gestalt)
target_compile_definitions(support_survey PRIVATE GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# A long run: RSS over N frames in one process and the heap a Workspace holds (docs/benchmarks.md).
add_executable(soak soak.cpp)
target_link_libraries(soak PRIVATE gestalt)
target_compile_definitions(soak PRIVATE GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_primitive bench_primitive.cpp)
target_link_libraries(bench_primitive PRIVATE gestalt benchmark::benchmark)
target_compile_definitions(bench_primitive PRIVATE GESTALT_BENCH_DATA_DIR="${GESTALT_BENCH_DATA_DIR}")

# gestalt calibrate's suggestion against the defaults on noisier synthetic sensors (docs/parameters.md).
add_executable(calibration_effect calibration_effect.cpp)
target_link_libraries(calibration_effect PRIVATE gestalt)
target_compile_definitions(calibration_effect PRIVATE GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The relation stage feature by feature (docs/benchmarks.md). Not part of `all`, like the label
# digest below: tools/run_benchmarks.sh builds it by name, and CI's build time stays as it was.
add_executable(bench_features EXCLUDE_FROM_ALL bench_features.cpp)
target_link_libraries(bench_features PRIVATE gestalt benchmark::benchmark)
target_compile_definitions(bench_features PRIVATE GESTALT_BENCH_DATA_DIR="${GESTALT_BENCH_DATA_DIR}" GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Labels and relation vectors per frame, to show a speed-up changes neither (docs/robustness.md):
# cmake --build build --target label_digest.
add_executable(label_digest EXCLUDE_FROM_ALL label_digest.cpp)
target_link_libraries(label_digest PRIVATE gestalt)
target_compile_definitions(label_digest PRIVATE GESTALT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
