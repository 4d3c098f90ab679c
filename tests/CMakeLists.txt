# One test binary per *_test.cc; tests/<dir> mirrors the source folder and links its library.
find_package(GTest REQUIRED)
include(GoogleTest)

# Labels: every test carries its folder's name (common, sim, render, tasks, flow, policy, eval,
# cli, smoke); `slow` marks the binaries that train networks or drive whole CLI runs (tens of
# seconds each), `egl` those that open an EGL context. `ctest --preset fast` skips `slow`;
# `ctest --preset release -LE egl` runs what works without a renderer.
set(MTP_SLOW_TESTS mtp_test act_test policy_overfit_test policy_training_test
    policy_samplers_test cli.env_cli_test cli.eval_cli_test cli.render_cli_test
    cli.suite_mpi_test cli.tasks_cli_test cli.train_cli_test cli.cmake_consumer_test
    cli.committed_results_test)
set(MTP_EGL_TESTS distractor_visibility_test eval_rollout_test gt_flow_replay_test gt_flow_test
    perturbation_test render_golden_test render_optimize_test renderer_test world_render_test
    cli.cli_fuzz_test cli.eval_cli_test cli.render_cli_test python.test_datasets_h5py python.test_env
    python.test_examples python.test_torchscript python.test_data_and_flow
    cli.suite_mpi_test smoke.bench_render)

# mtp_test_labels(NAME FOLDER_LABEL OUT): the label list of test binary or script NAME.
function(mtp_test_labels name folder out)
  set(labels ${folder})
  if(name IN_LIST MTP_SLOW_TESTS)
    list(APPEND labels slow)
  endif()
  if(name IN_LIST MTP_EGL_TESTS)
    list(APPEND labels egl)
  endif()
  set(${out} "${labels}" PARENT_SCOPE)
endfunction()

# `cmake --build --preset asan --target mtp_gtests` builds every GoogleTest binary and nothing else;
# mtp_gtests_<label> (common, sim, render, tasks, flow, policy, eval) those of one folder.
add_custom_target(mtp_gtests)

function(mtp_add_tests dir lib)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  get_filename_component(folder ${dir} NAME)
  if(folder STREQUAL "bench")
    set(folder eval)
  endif()
  foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE ${lib} GTest::gtest GTest::gmock GTest::gtest_main)
    add_dependencies(mtp_gtests ${name})
    if(NOT TARGET mtp_gtests_${folder})
      add_custom_target(mtp_gtests_${folder})
    endif()
    add_dependencies(mtp_gtests_${folder} ${name})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                         PROPERTIES ENVIRONMENT "MTP_ROOT=${PROJECT_SOURCE_DIR}"
                         WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    # Discovered tests exist only at ctest time: label them from a file ctest includes after
    # the discovery file (a list value cannot pass through gtest_discover_tests' PROPERTIES).
    mtp_test_labels(${name} ${folder} labels)
    set(label_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
    file(WRITE ${label_file}
         "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${labels}\")\nendif()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_file})
  endforeach()
endfunction()

mtp_add_tests(common mtp_common)
mtp_add_tests(sim mtp_sim)
# The render tests' hand-built scene (no World), compiled once for the binaries of sim/render.
add_library(mtp_example_scene STATIC sim/render/example_scene.cc)
target_link_libraries(mtp_example_scene PUBLIC mtp_sim)
mtp_add_tests(sim/render "mtp_render;mtp_example_scene")
# The golden-bytes test renders whole task episodes (the tasks' scenes, experts and conditions).
target_link_libraries(render_golden_test PRIVATE mtp_tasks)
mtp_add_tests(tasks mtp_tasks)
mtp_add_tests(flow mtp_flow)
mtp_add_tests(policy mtp_policy)
mtp_add_tests(bench mtp_eval)

# CLI tests: tests/bench/*.sh run against the built mtpbench (exit codes, one-line errors).
file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*_test.sh)
foreach(script ${cli_tests})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${script} $<TARGET_FILE:mtpbench>)
  mtp_test_labels(cli.${name} cli labels)
  set_tests_properties(cli.${name} PROPERTIES ENVIRONMENT "MTP_ROOT=${PROJECT_SOURCE_DIR}"
                                              LABELS "${labels}")
endforeach()

# Python tests (pytest, with Debian's python3: h5py and numpy come from Debian packages, not from
# whatever python3 comes first on PATH) against the built mtpbench.
file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
foreach(script ${python_tests})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME python.${name} COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${script})
  mtp_test_labels(python.${name} python labels)
  set_tests_properties(python.${name} PROPERTIES
                       ENVIRONMENT "MTP_ROOT=${PROJECT_SOURCE_DIR};MTPBENCH=$<TARGET_FILE:mtpbench>;PYTHONPATH=${CMAKE_BINARY_DIR}/python"
                       LABELS "${labels}")
endforeach()

# Every microbenchmark binary runs once with a tiny budget so it cannot rot.
foreach(b ${MTP_MICROBENCHMARKS})
  add_test(NAME smoke.${b} COMMAND ${b} --benchmark_min_time=0.0001 --benchmark_format=json
                                         --benchmark_out=${CMAKE_BINARY_DIR}/${b}.smoke.json)
  mtp_test_labels(smoke.${b} smoke labels)
  set_tests_properties(smoke.${b} PROPERTIES ENVIRONMENT "MTP_ROOT=${PROJECT_SOURCE_DIR};MTP_BENCH_SMOKE=1"
                                             LABELS "${labels}")
endforeach()
