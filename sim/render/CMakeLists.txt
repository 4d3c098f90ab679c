# mtp_render: EGL context, GL renderer of a sim::SceneDescription, perturbations, GT flow.
mtp_add_library(mtp_render GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
                DEPS mtp_sim ${OpenCV_LIBS} assimp::assimp PkgConfig::EPOXY PkgConfig::EGL)
