# A project outside this repository's build that links an installed mtpbench
# (tests/bench/cmake_consumer_test.sh configures it with CMAKE_PREFIX_PATH = the install prefix).
cmake_minimum_required(VERSION 3.25)
project(mtpbench_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(mtpbench 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE mtpbench::mtp_tasks mtpbench::mtp_policy)
