# Where the libraries' headers are: the source tree when built, include/mtpbench when installed
# (cmake/install.cmake exports the libraries for find_package(mtpbench)).
set(MTP_INCLUDE_DIRS $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/mtpbench>)

# mtp_add_library(NAME GLOB <pattern>... DEPS <targets>...)
# One static library per source folder; sources are the folder's .cc files, so adding
# a file (a new task or policy folder) needs no CMake edit.
function(mtp_add_library name)
  cmake_parse_arguments(ARG "" "" "GLOB;DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${ARG_GLOB})
  if(NOT sources)  # a folder whose first source has not landed yet
    set(sources ${CMAKE_CURRENT_BINARY_DIR}/${name}_empty.cc)
    file(WRITE ${sources} "// no sources yet\n")
  endif()
  add_library(${name} STATIC ${sources})
  target_include_directories(${name} PUBLIC ${MTP_INCLUDE_DIRS})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
endfunction()
