# mtp_tasks: task interface, the five tasks (one folder each), experts, registry, env, datasets.
mtp_add_library(mtp_tasks GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cc
                DEPS mtp_sim mtp_render ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json)
target_include_directories(mtp_tasks PUBLIC ${HDF5_C_INCLUDE_DIRS})
