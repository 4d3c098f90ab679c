#include "tasks/poke_cube/poke_cube.h"

#include "tasks/poke_cube/expert.h"

namespace mtp::tasks {

PokeCube::PokeCube()
    : Task({"PokeCube", 50, 10.0, MakeCamera({0.3, 0, 0.6}, {-0.1, 0, 0.1}, 128, M_PI / 2),
            MakeCamera({0.6, 0.7, 0.6}, {0.2, 0.2, 0.35}, 512, 1.0)}) {}

void PokeCube::Load(sim::World& world) {
  cube_ = world.AddActor(BoxSpec("cube", Eigen::Vector3d::Constant(kCubeHalf), Rgb255(255, 0, 0)));
  peg_ = world.AddActor(BoxSpec(
      "peg", Eigen::Vector3d(kPegHalfLength, kPegHalfWidth, kPegHalfWidth), Rgb255(12, 42, 160)));
  goal_ = world.AddActor(GoalMarkerSpec("goal_region", kGoalRadius));
}

void PokeCube::Initialize(sim::World& world, std::mt19937_64& rng) {
  InitializeRobot(world, rng, sim::DefaultBasePose());
  sim::Pose peg;
  peg.p = Eigen::Vector3d(Uniform(rng, -0.1, 0.1), Uniform(rng, -0.1, 0.1), kPegHalfWidth);
  sim::Pose cube;
  cube.p = Eigen::Vector3d(peg.p.x() + 0.22, Uniform(rng, -0.1, 0.1), kCubeHalf);
  cube.q = Eigen::Quaterniond(
      Eigen::AngleAxisd(Uniform(rng, -M_PI / 6, M_PI / 6), Eigen::Vector3d::UnitZ()));
  sim::Pose goal;
  goal.p = Eigen::Vector3d(cube.p.x() + 0.1, cube.p.y(), 0.001);
  world.SetActorPose(peg_, peg);
  world.SetActorPose(cube_, cube);
  world.SetActorPose(goal_, goal);
}

Eigen::Vector3d PokeCube::PegHead(const sim::World& world) const {
  const sim::Pose peg = world.ActorPose(peg_);
  return peg.p + peg.q * Eigen::Vector3d(kPegHalfLength, 0, 0);
}

Eigen::Vector3d PokeCube::FlagHead(const sim::World& world) const {
  return world.ActorPose(peg_).p + Eigen::Vector3d(kPegHalfLength, 0, 0);
}

Flags PokeCube::Evaluate(const sim::World& world) const {
  const sim::Pose cube = world.ActorPose(cube_);
  const sim::Pose peg = world.ActorPose(peg_);
  const Eigen::Vector3d goal = world.ActorPose(goal_).p;
  const Eigen::Vector3d head = FlagHead(world);
  const Eigen::Vector3d tcp = world.robot().tcp_pose().p;
  const double cube_to_goal = (cube.p.head<2>() - goal.head<2>()).norm();
  const double head_to_cube = (head.head<2>() - cube.p.head<2>()).norm();
  const double angle_diff = std::abs(WrapAngle(Yaw(peg.q) - Yaw(cube.q)));
  const double tcp_to_peg = (tcp - peg.p).norm();
  const bool placed = cube_to_goal < kGoalRadius;
  const bool is_static = IsRobotStatic(world, 0.2);
  const bool close = head_to_cube <= kCubeHalf + 0.005;
  const bool aligned = angle_diff < 0.05;
  Flags f;
  f.SetBool("success", placed && is_static);
  f.SetBool("is_cube_placed", placed);
  f.SetBool("is_robot_static", is_static);
  f.SetBool("is_peg_grasped", IsGrasping(world, peg_));
  f.SetBool("is_peg_cube_close", close);
  f.SetBool("is_peg_cube_aligned", aligned);
  f.SetBool("is_peg_cube_fit", close && aligned);
  f.SetBool("reached", tcp_to_peg < 0.01);
  f.SetNumber("tcp_to_peg_dist", tcp_to_peg);
  f.SetNumber("head_to_cube_dist", head_to_cube);
  f.SetNumber("angle_diff", angle_diff);
  f.SetNumber("cube_to_goal_dist", cube_to_goal);
  f.SetNumber("cube_to_goal_dist_3d", (cube.p - goal).norm());
  f.SetNumber("arm_qvel_norm", world.robot().qvel().head(sim::Robot::kArmDof).norm());
  return f;
}

double PokeCube::DenseReward(const Flags& flags) const {
  if (flags.success()) return max_reward();
  double r = 2 * ShapedReward(5 * flags.Number("tcp_to_peg_dist"));
  if (flags.Bool("is_peg_grasped") && flags.Bool("reached")) {
    r = 4 + ShapedReward(5 * flags.Number("head_to_cube_dist")) +
        ShapedReward(5 * flags.Number("angle_diff"));
    if (flags.Bool("is_peg_cube_fit"))
      r = 7 + ShapedReward(5 * flags.Number("cube_to_goal_dist_3d"));
  }
  // ManiSkill adds the stillness bonus whenever the cube is placed, whatever the stage.
  if (flags.Bool("is_cube_placed")) r += ShapedReward(5 * flags.Number("arm_qvel_norm"));
  return r;
}

std::vector<NamedState> PokeCube::PrivilegedState(const sim::World& world) const {
  const sim::Pose cube = world.ActorPose(cube_);
  const sim::Pose peg = world.ActorPose(peg_);
  const Eigen::Vector3d goal = world.ActorPose(goal_).p;
  const Eigen::Vector3d tcp = world.robot().tcp_pose().p;
  return {{"cube_pose", PoseVector(cube)},
          {"peg_pose", PoseVector(peg)},
          {"goal_pos", goal},
          {"tcp_to_peg_pos", peg.p - tcp},
          {"peg_to_cube_pos", cube.p - peg.p},
          {"cube_to_goal_pos", goal - cube.p},
          {"peghead_to_cube_pos", cube.p - PegHead(world)}};
}

std::optional<Eigen::Vector3d> PokeCube::Goal(const sim::World& world) const {
  return world.ActorPose(goal_).p;
}

std::unique_ptr<Expert> PokeCube::MakeExpert() const {
  return std::make_unique<PokeCubeExpert>(*this);
}

}  // namespace mtp::tasks
