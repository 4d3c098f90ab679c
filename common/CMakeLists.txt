# The commit the binaries are built from, regenerated at every build (cmake/git_info.cmake).
set(git_info_cc ${CMAKE_CURRENT_BINARY_DIR}/git_info.cc)
add_custom_target(mtp_git_info
                  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${git_info_cc}
                          -DVERSION=${PROJECT_VERSION}
                          -P ${PROJECT_SOURCE_DIR}/cmake/git_info.cmake
                  BYPRODUCTS ${git_info_cc}
                  COMMENT "git describe")
add_library(mtp_common config.cc config_fields.cc files.cc machine.cc progress.cc ${git_info_cc})
add_dependencies(mtp_common mtp_git_info)
target_include_directories(mtp_common PUBLIC ${MTP_INCLUDE_DIRS})
target_compile_definitions(mtp_common PRIVATE MTP_SOURCE_DIR="${MTP_SOURCE_DIR}")
target_link_libraries(mtp_common PUBLIC yaml-cpp spdlog::spdlog Eigen3::Eigen ${CMAKE_DL_LIBS})

# Zip integrity checks (checkpoints); minizip stays private so its headers reach no other target.
add_library(mtp_zip STATIC zip_check.cc)
target_link_libraries(mtp_zip PUBLIC mtp_common PRIVATE PkgConfig::MINIZIP)
