# One test binary per *_test.cc; tests/<dir> mirrors the source folder and links its library.
find_package(GTest REQUIRED)
include(GoogleTest)

function(mtp_add_tests dir lib)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE ${lib} GTest::gtest GTest::gmock GTest::gtest_main)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "MTP_ROOT=${PROJECT_SOURCE_DIR}"
                         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  endforeach()
endfunction()

mtp_add_tests(common mtp_common)
mtp_add_tests(sim mtp_sim)
# The render tests' hand-built scene (no World), compiled once for the binaries of sim/render.
add_library(mtp_example_scene STATIC sim/render/example_scene.cc)
target_link_libraries(mtp_example_scene PUBLIC mtp_sim)
mtp_add_tests(sim/render "mtp_render;mtp_example_scene")
mtp_add_tests(tasks mtp_tasks)
mtp_add_tests(flow mtp_flow)
mtp_add_tests(policy mtp_policy)
mtp_add_tests(bench mtp_eval)

# CLI tests: tests/bench/*.sh run against the built mtpbench (exit codes, one-line errors).
file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*_test.sh)
foreach(script ${cli_tests})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${script} $<TARGET_FILE:mtpbench>)
  set_tests_properties(cli.${name} PROPERTIES ENVIRONMENT "MTP_ROOT=${PROJECT_SOURCE_DIR}")
endforeach()

# Every microbenchmark binary runs once with a tiny budget so it cannot rot.
foreach(b ${MTP_MICROBENCHMARKS})
  add_test(NAME smoke.${b} COMMAND ${b} --benchmark_min_time=0.0001 --benchmark_format=json
                                         --benchmark_out=${CMAKE_BINARY_DIR}/${b}.smoke.json)
  set_tests_properties(smoke.${b} PROPERTIES ENVIRONMENT "MTP_ROOT=${PROJECT_SOURCE_DIR};MTP_BENCH_SMOKE=1")
endforeach()
