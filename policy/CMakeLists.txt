# mtp_policy: libtorch encoders, conditional U-Net, samplers, policies, normaliser, training.
mtp_add_library(mtp_policy GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cc
                DEPS mtp_tasks mtp_flow ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json)
