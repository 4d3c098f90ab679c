# mtp_policy: libtorch encoders, conditional U-Net, samplers, policies, normaliser, training.
# Of the simulation it links only the dataset types: no Bullet, EGL or HDF5.
mtp_add_library(mtp_policy GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cc
                DEPS mtp_dataset mtp_flow mtp_zip ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json)
