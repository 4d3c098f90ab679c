#include "tasks/pull_cube/pull_cube.h"

#include "tasks/pull_cube/expert.h"

namespace mtp::tasks {

PullCube::PullCube()
    : Task({"PullCube", 50, 3.0, MakeCamera({-0.5, 0, 0.25}, {0.2, 0, -0.5}, 128, M_PI / 2),
            MakeCamera({0.6, 0.7, 0.6}, {0, 0, 0.35}, 512, 1.0)}) {}

void PullCube::Load(sim::World& world) {
  cube_ =
      world.AddActor(BoxSpec("cube", Eigen::Vector3d::Constant(kHalfSize), Rgb255(12, 42, 160)));
  goal_ = world.AddActor(GoalMarkerSpec("goal_region", kGoalRadius));
}

void PullCube::Initialize(sim::World& world, std::mt19937_64& rng) {
  InitializeRobot(world, rng, sim::DefaultBasePose());
  sim::Pose cube;
  cube.p = Eigen::Vector3d(Uniform(rng, -0.1, 0.1), Uniform(rng, -0.1, 0.1), kHalfSize);
  world.SetActorPose(cube_, cube);
  sim::Pose goal;
  goal.p = Eigen::Vector3d(cube.p.x() - 0.2, cube.p.y(), 0.001);
  world.SetActorPose(goal_, goal);
}

Flags PullCube::Evaluate(const sim::World& world) const {
  const Eigen::Vector3d cube = world.ActorPose(cube_).p;
  const Eigen::Vector3d goal = world.ActorPose(goal_).p;
  const Eigen::Vector3d pull_point = cube + Eigen::Vector3d(kHalfSize + 0.01, 0, 0);
  const double d_goal = (cube.head<2>() - goal.head<2>()).norm();
  const double d_pull = (pull_point - world.robot().tcp_pose().p).norm();
  Flags f;
  f.SetBool("success", d_goal < kGoalRadius);
  f.SetBool("reached", d_pull < 0.01);
  f.SetNumber("cube_to_goal_dist", d_goal);
  f.SetNumber("tcp_to_pull_dist", d_pull);
  return f;
}

double PullCube::DenseReward(const Flags& flags) const {
  if (flags.success()) return max_reward();
  const double reached = flags.Bool("reached") ? 1.0 : 0.0;
  return ShapedReward(5 * flags.Number("tcp_to_pull_dist")) +
         reached * ShapedReward(5 * flags.Number("cube_to_goal_dist"));
}

std::vector<NamedState> PullCube::PrivilegedState(const sim::World& world) const {
  return {{"goal_pos", world.ActorPose(goal_).p}, {"obj_pose", PoseVector(world.ActorPose(cube_))}};
}

std::optional<Eigen::Vector3d> PullCube::Goal(const sim::World& world) const {
  return world.ActorPose(goal_).p;
}

std::unique_ptr<Expert> PullCube::MakeExpert() const {
  return std::make_unique<PullCubeExpert>(*this);
}

}  // namespace mtp::tasks
