# The Python front: `import mtpbench` (python/mtpbench/__init__.py over the pybind11 extension
# `mtpbench._core`), built into build/<preset>/python/ so that PYTHONPATH=build/release/python
# imports it from the build tree; `cmake --install` puts it under lib/python3/dist-packages.
# Built for Debian's /usr/bin/python3 (its numpy), whatever python3 comes first on PATH.
set(PYBIND11_FINDPYTHON ON)
set(Python_EXECUTABLE /usr/bin/python3)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "pybind11 not found: no Python module (scripts/install-deps.sh installs it)")
  return()
endif()
# The libraries the module links (no libtorch) are built position-independent, as a shared
# object needs them.
set_target_properties(mtp_common mtp_sim mtp_render mtp_tasks mtp_flow
                      PROPERTIES POSITION_INDEPENDENT_CODE ON)
set(package_dir ${CMAKE_BINARY_DIR}/python/mtpbench)
pybind11_add_module(mtpbench_core MODULE NO_EXTRAS core.cc)  # NO_EXTRAS: no LTO, whose link warns
set_target_properties(mtpbench_core PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${package_dir})
target_include_directories(mtpbench_core PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(mtpbench_core PRIVATE mtp_tasks mtp_render mtp_flow nlohmann_json::nlohmann_json)
# The pure-Python part, copied beside the extension at every build.
add_custom_command(TARGET mtpbench_core POST_BUILD
                   COMMAND ${CMAKE_COMMAND} -E copy_if_different
                           ${CMAKE_CURRENT_SOURCE_DIR}/mtpbench/__init__.py ${package_dir}/__init__.py)
install(DIRECTORY ${package_dir} DESTINATION lib/python3/dist-packages)
