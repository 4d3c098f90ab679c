# `cmake --install build/release [--prefix P]`: the mtpbench binary, the libraries with their
# headers (include/mtpbench/<folder>/...), the assets and configs they read
# (share/mtpbench: point MTP_ROOT there where the source tree is gone), and a CMake package, so
# that another project links them with
#
#   find_package(mtpbench REQUIRED)             # CMAKE_PREFIX_PATH=P
#   target_link_libraries(app PRIVATE mtpbench::mtp_tasks)   # or mtp_policy, mtp_eval, ...
#
# tests/bench/cmake_consumer_test.sh installs into a temporary prefix and builds
# tests/cmake_consumer against it.
include(CMakePackageConfigHelpers)
set(MTP_LIBRARIES mtp_common mtp_zip mtp_sim mtp_render mtp_dataset mtp_tasks mtp_flow mtp_policy
                  mtp_eval)
install(TARGETS mtpbench RUNTIME DESTINATION bin)
install(TARGETS ${MTP_LIBRARIES} EXPORT mtpbenchTargets ARCHIVE DESTINATION lib/mtpbench)
foreach(folder common sim tasks flow policy bench/eval)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${folder}/ DESTINATION include/mtpbench/${folder}
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/assets ${PROJECT_SOURCE_DIR}/configs
        DESTINATION share/mtpbench)
install(EXPORT mtpbenchTargets NAMESPACE mtpbench:: DESTINATION lib/cmake/mtpbench)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/mtpbenchConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/mtpbenchConfig.cmake
                              INSTALL_DESTINATION lib/cmake/mtpbench)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/mtpbenchConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/mtpbenchConfig.cmake ${CMAKE_BINARY_DIR}/mtpbenchConfigVersion.cmake
        DESTINATION lib/cmake/mtpbench)
