// The "default" physics scene: the Panda at its rest pose with seeded arm noise and one blue cube
// (half-size 2 cm, edge 4 cm, PushCube's cube) at a seeded position on the table. `mtpbench env
// --scene default`, `mtpbench render --scene default` and bench_physics step it; the render
// tests' ExampleScene (tests/sim/render/example_scene.h) draws the same cube without a World.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/world.h"

namespace mtp::sim {

inline constexpr double kDefaultCubeHalfSize = 0.02;  // m
inline constexpr Color kDefaultCubeColor = {12.f / 255, 42.f / 255, 160.f / 255, 1};

// The default cube (actor "cube") with its centre at `position` (m, world frame).
ActorSpec DefaultCubeSpec(const Eigen::Vector3d& position);

// Names of the physics scenes BuildScene knows ("default").
std::vector<std::string> SceneNames();

// Builds scene `name` into a freshly constructed `world`: the robot at the rest pose + N(0, 0.02)
// rad on the 7 arm joints and the cube at x, y uniform in [-0.1, 0.1) m, both drawn from `seed`.
// Throws InputError for an unknown name, listing the known ones.
void BuildScene(const std::string& name, std::uint64_t seed, World* world);

}  // namespace mtp::sim
