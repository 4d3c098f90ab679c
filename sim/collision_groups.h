// Collision groups of the world's bodies, shared by World and the Panda: who may collide with
// whom is decided in the broadphase. Internal to sim/.
#pragma once

namespace mtp::sim::internal {

constexpr int kGroupActor = 1;
constexpr int kGroupStatic = 2;
constexpr int kGroupGround = 4;
constexpr int kGroupRobot = 8;
constexpr int kGroupRobotBase = 16;

}  // namespace mtp::sim::internal
