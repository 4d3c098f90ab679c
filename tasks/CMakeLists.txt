# mtp_dataset: the in-memory demonstration dataset (tasks/dataset.h), header only, so that the
# training code (mtp_policy) needs none of the simulation to train on one.
add_library(mtp_dataset INTERFACE)
target_include_directories(mtp_dataset INTERFACE ${MTP_INCLUDE_DIRS})

# mtp_tasks: task interface, the five tasks (one folder each), experts, registry, env, datasets.
mtp_add_library(mtp_tasks GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cc
                DEPS mtp_dataset mtp_sim mtp_render ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json)
target_include_directories(mtp_tasks PUBLIC ${HDF5_C_INCLUDE_DIRS})
