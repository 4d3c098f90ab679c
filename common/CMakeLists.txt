add_library(mtp_common config.cc config_fields.cc machine.cc progress.cc)
target_include_directories(mtp_common PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(mtp_common PRIVATE MTP_SOURCE_DIR="${MTP_SOURCE_DIR}")
target_link_libraries(mtp_common PUBLIC yaml-cpp spdlog::spdlog Eigen3::Eigen)
