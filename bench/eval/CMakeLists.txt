# mtp_eval: the evaluation runner (batched rollouts), run records, suites, tables and plots. The
# CLI (bench/cli) only parses flags and calls it.
mtp_add_library(mtp_eval GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
                DEPS mtp_policy nlohmann_json::nlohmann_json)
# The commit the binary was configured at, for run records (re-run cmake to refresh it).
execute_process(COMMAND git describe --always --dirty
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE MTP_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE git_rc)
if(NOT git_rc EQUAL 0 OR MTP_GIT_DESCRIBE STREQUAL "")
  set(MTP_GIT_DESCRIBE "unknown")
endif()
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/record.cc PROPERTIES
                            COMPILE_DEFINITIONS "MTP_GIT_DESCRIBE=\"${MTP_GIT_DESCRIBE}\"")
