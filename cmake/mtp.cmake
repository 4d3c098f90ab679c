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
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
endfunction()
