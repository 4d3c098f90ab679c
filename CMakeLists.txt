cmake_minimum_required(VERSION 3.25)
project(mtpbench VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(MTP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MTP_BUILD_BENCH "Build the Google Benchmark microbenchmarks" ON)
option(MTP_WERROR "Treat compiler warnings as errors (-Werror)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Directory the binaries read assets/ and configs/ from unless --assets overrides it.
set(MTP_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# Imported targets are directory-scoped, so every dependency is found here, once.
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
pkg_check_modules(MINIZIP REQUIRED IMPORTED_TARGET minizip)
find_package(orocos_kdl REQUIRED)
# kdl_parser's own CMake config drags in ROS's ament tooling (it needs Python modules a plain
# Debian machine lacks); the library and header are plain, so find them directly.
find_library(KDL_PARSER_LIBRARY kdl_parser REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio video optflow)
find_package(assimp REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenMP)
# Set Torch_DIR to a CUDA libtorch to build the same code for --device cuda.
find_package(Torch REQUIRED)

include(cmake/mtp.cmake)
add_compile_options(-Wall -Wextra)
if(MTP_WERROR)
  add_compile_options(-Werror)
endif()

add_subdirectory(common)   # errors, config helpers, logging, progress: used by every folder
add_subdirectory(sim)      # Bullet world, Panda, kinematics, controllers; sim/render: EGL renderer
add_subdirectory(tasks)    # the five tasks, experts, registry, env, datasets
add_subdirectory(flow)     # optical flow estimators, ring buffer, cache (no torch)
add_subdirectory(policy)   # libtorch networks, samplers, policies, training
add_subdirectory(bench)    # mtpbench CLI and microbenchmarks
add_subdirectory(python)   # `import mtpbench`: the task environments from Python (pybind11)

if(MTP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(cmake/install.cmake)  # cmake --install: binary, libraries, headers, find_package(mtpbench)
