# bench: the mtpbench command-line tool (one cmd_<name>.cc per subcommand) and the Google
# Benchmark microbenchmarks (micro/bench_<subject>.cc, one binary each).
add_subdirectory(eval)

file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
add_executable(mtpbench ${cli_sources})
target_include_directories(mtpbench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(mtpbench PRIVATE mtp_eval mtp_policy CLI11::CLI11 nlohmann_json::nlohmann_json)

if(MTP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB micro_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/micro/bench_*.cc)
  set(MTP_MICROBENCHMARKS "" CACHE INTERNAL "")
  foreach(src ${micro_sources})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE mtp_policy mtp_tasks benchmark::benchmark)
    list(APPEND MTP_MICROBENCHMARKS ${name})
  endforeach()
  set(MTP_MICROBENCHMARKS ${MTP_MICROBENCHMARKS} CACHE INTERNAL "")
endif()
