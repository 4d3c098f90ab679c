# mtp_sim: Bullet world (double precision), Panda, KDL kinematics, controllers.

set(MTP_BULLET_LIBS BulletDynamics-float64 BulletCollision-float64 LinearMath-float64)
mtp_add_library(mtp_sim GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
                DEPS mtp_common ${MTP_BULLET_LIBS} PkgConfig::URDFDOM ${orocos_kdl_LIBRARIES}
                     ${KDL_PARSER_LIBRARY} assimp::assimp spdlog::spdlog)
target_compile_definitions(mtp_sim PUBLIC BT_USE_DOUBLE_PRECISION)
target_include_directories(mtp_sim SYSTEM PUBLIC /usr/include/bullet ${orocos_kdl_INCLUDE_DIRS})

add_subdirectory(render)
