# mtp_eval: the evaluation runner (batched rollouts), run records, suites, tables and plots. The
# CLI (bench/cli) only parses flags and calls it.
mtp_add_library(mtp_eval GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
                DEPS mtp_policy mtp_tasks nlohmann_json::nlohmann_json)

# Suites across processes (`mpirun -np N mtpbench suite ...`) when an MPI library is installed;
# without one mtpbench builds and runs suites in one process.
find_package(MPI COMPONENTS CXX)
find_package(Threads REQUIRED)
target_link_libraries(mtp_eval PUBLIC Threads::Threads)
if(MPI_CXX_FOUND)
  target_compile_definitions(mtp_eval PRIVATE MTP_HAVE_MPI)
  target_link_libraries(mtp_eval PUBLIC MPI::MPI_CXX)
endif()
