#include "tasks/push_cube/push_cube.h"

#include "tasks/push_cube/expert.h"

namespace mtp::tasks {

PushCube::PushCube()
    : Task({"PushCube", 50, 4.0, MakeCamera({0.3, 0, 0.6}, {-0.1, 0, 0.1}, 128, M_PI / 2),
            MakeCamera({0.6, 0.7, 0.6}, {0, 0, 0.35}, 512, 1.0)}) {}

void PushCube::Load(sim::World& world) {
  cube_ =
      world.AddActor(BoxSpec("cube", Eigen::Vector3d::Constant(kHalfSize), Rgb255(12, 42, 160)));
  goal_ = world.AddActor(GoalMarkerSpec("goal_region", kGoalRadius));
}

void PushCube::Initialize(sim::World& world, std::mt19937_64& rng) {
  InitializeRobot(world, rng, sim::DefaultBasePose());
  sim::Pose cube;
  cube.p = Eigen::Vector3d(Uniform(rng, -0.1, 0.1), Uniform(rng, -0.1, 0.1), kHalfSize);
  world.SetActorPose(cube_, cube);
  sim::Pose goal;
  goal.p = Eigen::Vector3d(cube.p.x() + 0.2, cube.p.y(), 0.001);
  world.SetActorPose(goal_, goal);
}

Flags PushCube::Evaluate(const sim::World& world) const {
  const Eigen::Vector3d cube = world.ActorPose(cube_).p;
  const Eigen::Vector3d goal = world.ActorPose(goal_).p;
  const Eigen::Vector3d push_point = cube + Eigen::Vector3d(-kHalfSize - 0.005, 0, 0);
  const double d_goal = (cube.head<2>() - goal.head<2>()).norm();
  const double d_push = (push_point - world.robot().tcp_pose().p).norm();
  const bool placed = d_goal < kGoalRadius;
  const bool on_table = cube.z() < kHalfSize + 0.005;
  Flags f;
  f.SetBool("success", placed && on_table);
  f.SetBool("placed", placed);
  f.SetBool("on_table", on_table);
  f.SetBool("reached", d_push < 0.01);
  f.SetNumber("cube_to_goal_dist", d_goal);
  f.SetNumber("cube_z", cube.z());
  f.SetNumber("tcp_to_push_dist", d_push);
  return f;
}

double PushCube::DenseReward(const Flags& flags) const {
  if (flags.success()) return max_reward();
  const double reached = flags.Bool("reached") ? 1.0 : 0.0;
  const double place = ShapedReward(5 * flags.Number("cube_to_goal_dist"));
  double r = ShapedReward(5 * flags.Number("tcp_to_push_dist"));
  r += place * reached;
  r += place * ShapedReward(5 * std::abs(flags.Number("cube_z") - kHalfSize)) * reached;
  return r;
}

std::vector<NamedState> PushCube::PrivilegedState(const sim::World& world) const {
  return {{"goal_pos", world.ActorPose(goal_).p}, {"obj_pose", PoseVector(world.ActorPose(cube_))}};
}

std::optional<Eigen::Vector3d> PushCube::Goal(const sim::World& world) const {
  return world.ActorPose(goal_).p;
}

std::unique_ptr<Expert> PushCube::MakeExpert() const {
  return std::make_unique<PushCubeExpert>(*this);
}

}  // namespace mtp::tasks
