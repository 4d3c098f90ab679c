# mtp_eval: the evaluation runner (batched rollouts), run records, suites, tables and plots. The
# CLI (bench/cli) only parses flags and calls it.
mtp_add_library(mtp_eval GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
                DEPS mtp_policy nlohmann_json::nlohmann_json)
