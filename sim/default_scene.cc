#include "sim/default_scene.h"

#include <random>

#include "common/config_fields.h"
#include "common/error.h"

namespace mtp::sim {

ActorSpec DefaultCubeSpec(const Eigen::Vector3d& position) {
  ActorSpec cube;
  cube.name = "cube";
  cube.shape.type = ShapeType::kBox;
  cube.shape.size = Eigen::Vector3d::Constant(kDefaultCubeHalfSize);
  cube.color = kDefaultCubeColor;
  cube.pose.p = position;
  return cube;
}

std::vector<std::string> SceneNames() { return {"default"}; }

void BuildScene(const std::string& name, std::uint64_t seed, World* world) {
  if (name != "default") throw InputError(UnknownName("scene", name, SceneNames()));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::uniform_real_distribution<double> xy(-0.1, 0.1);
  Eigen::VectorXd q = RestQpos();
  for (int i = 0; i < Robot::kArmDof; ++i) q[i] += noise(rng);
  world->robot().SetQpos(q);
  const double x = xy(rng), y = xy(rng);
  world->AddActor(DefaultCubeSpec(Eigen::Vector3d(x, y, kDefaultCubeHalfSize)));
}

}  // namespace mtp::sim
