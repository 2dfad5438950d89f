# The gestalt command-line tool: one translation unit per command, so commands build in parallel
# and a change to one rebuilds only it.
add_executable(gestalt_cli
  cli/main.cpp cli/cmd_eval.cpp cli/eval_shapes.cpp cli/cmd_info.cpp cli/cmd_segment.cpp
  cli/cmd_shapes.cpp cli/cmd_synth.cpp cli/cmd_train.cpp cli/cmd_calibrate.cpp)
set_target_properties(gestalt_cli PROPERTIES OUTPUT_NAME gestalt)
target_link_libraries(gestalt_cli PRIVATE gestalt gestalt_warnings)
if(GESTALT_HAVE_OPENCV)
  target_link_libraries(gestalt_cli PRIVATE gestalt_opencv)
endif()
install(TARGETS gestalt_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The default model: installed beside the executable (PREFIX/share/gestalt/models/structural),
# found from the source tree when run from a build tree (tools/cli/model.hpp, default_model_dir).
target_compile_definitions(gestalt_cli PRIVATE GESTALT_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/models/structural"
  GESTALT_INSTALL_DATADIR="${CMAKE_INSTALL_DATADIR}")
