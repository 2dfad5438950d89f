# The Python module: the package gestalt/ (tools/python/gestalt/*.py) with the compiled _gestalt
# beside it, laid out in the build tree as BUILD/python/gestalt so that PYTHONPATH=BUILD/python
# imports it, and installed into Python's site directory under the install prefix (or into
# GESTALT_PYTHON_INSTALL_DIR).
pybind11_add_module(gestalt_python MODULE NO_EXTRAS module.cpp)  # NO_EXTRAS: no LTO (one TU; it only slowed the link)
set_target_properties(gestalt_python PROPERTIES OUTPUT_NAME _gestalt LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/gestalt)
target_link_libraries(gestalt_python PRIVATE gestalt gestalt_warnings)
target_compile_definitions(gestalt_python PRIVATE GESTALT_SOURCE_MODEL_DIR="${PROJECT_SOURCE_DIR}/models/structural"
  GESTALT_INSTALLED_MODEL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/gestalt/models/structural")
file(GLOB _py CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gestalt/*.py)
foreach(f ${_py})
  get_filename_component(n ${f} NAME)
  configure_file(${f} ${CMAKE_BINARY_DIR}/python/gestalt/${n} COPYONLY)
endforeach()
if(NOT GESTALT_PYTHON_INSTALL_DIR)
  # PREFIX/lib/pythonX.Y/dist-packages where the interpreter's own paths say dist-packages
  # (Debian: on sys.path for PREFIX /usr/local), else site-packages.
  execute_process(COMMAND ${PYTHON_EXECUTABLE} -c
    "import sys, sysconfig; print('lib/python%d.%d/%s' % (sys.version_info[0], sys.version_info[1], 'dist-packages' if 'dist-packages' in sysconfig.get_path('platlib') else 'site-packages'))"
    OUTPUT_VARIABLE _rel OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(GESTALT_PYTHON_INSTALL_DIR ${_rel})  # relative: cmake --install --prefix P puts it under P
endif()
install(TARGETS gestalt_python LIBRARY DESTINATION ${GESTALT_PYTHON_INSTALL_DIR}/gestalt)
install(FILES ${_py} DESTINATION ${GESTALT_PYTHON_INSTALL_DIR}/gestalt)
message(STATUS "gestalt: Python module ON (${PYTHON_EXECUTABLE}; installs into PREFIX/${GESTALT_PYTHON_INSTALL_DIR})")
