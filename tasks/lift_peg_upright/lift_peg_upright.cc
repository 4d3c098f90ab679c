#include "tasks/lift_peg_upright/lift_peg_upright.h"

#include "tasks/lift_peg_upright/expert.h"

namespace mtp::tasks {

LiftPegUpright::LiftPegUpright()
    : Task({"LiftPegUpright", 50, 3.0, MakeCamera({0.3, 0, 0.6}, {-0.1, 0, 0.1}, 128, M_PI / 2),
            MakeCamera({0.6, 0.7, 0.6}, {0, 0, 0.35}, 512, 1.0), "pd_ee_delta_pose"}) {}

void LiftPegUpright::Load(sim::World& world) {
  sim::ActorSpec spec =
      BoxSpec("peg", Eigen::Vector3d(kHalfLength, kHalfWidth, kHalfWidth), Rgb255(12, 42, 160));
  // Two coloured halves: -x red, +x blue.
  for (int side : {-1, 1}) {
    sim::VisualGeom v;
    v.shape.type = sim::ShapeType::kBox;
    v.shape.size = Eigen::Vector3d(kHalfLength / 2, kHalfWidth, kHalfWidth);
    v.local.p = Eigen::Vector3d(side * kHalfLength / 2, 0, 0);
    v.color = side < 0 ? Rgb255(176, 14, 14) : Rgb255(12, 42, 160);
    spec.visuals.push_back(v);
  }
  peg_ = world.AddActor(spec);
}

void LiftPegUpright::Initialize(sim::World& world, std::mt19937_64& rng) {
  InitializeRobot(world, rng, sim::DefaultBasePose());
  sim::Pose peg;
  peg.p = Eigen::Vector3d(Uniform(rng, -0.1, 0.1), Uniform(rng, -0.1, 0.1), kHalfWidth);
  peg.q = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  world.SetActorPose(peg_, peg);
}

Flags LiftPegUpright::Evaluate(const sim::World& world) const {
  const sim::Pose peg = world.ActorPose(peg_);
  const Eigen::Matrix3d r = peg.q.normalized().toRotationMatrix();
  const double euler_z = std::atan2(-r(0, 1), r(0, 0));
  const bool upright = std::abs(std::abs(euler_z) - M_PI / 2) < 0.08;
  const double axis_dot_z = std::clamp(std::abs(r(2, 0)), 0.0, 1.0);
  const double vertical_angle = std::acos(axis_dot_z);
  const bool close_to_table = std::abs(peg.p.z() - kHalfLength) < 0.005;
  const double tcp_to_peg = (world.robot().tcp_pose().p - peg.p).norm();
  Flags f;
  f.SetBool("success", upright && close_to_table);
  f.SetBool("is_peg_upright", upright);
  f.SetNumber("euler_z", euler_z);
  f.SetBool("is_vertical", vertical_angle < 0.08);
  f.SetNumber("vertical_angle", vertical_angle);
  f.SetNumber("axis_dot_z", axis_dot_z);
  f.SetBool("close_to_table", close_to_table);
  f.SetNumber("peg_z", peg.p.z());
  f.SetBool("is_peg_grasped", IsGrasping(world, peg_));
  f.SetNumber("tcp_to_peg_dist", tcp_to_peg);
  return f;
}

double LiftPegUpright::DenseReward(const Flags& flags) const {
  if (flags.success()) return max_reward();
  const double reach =
      flags.Bool("is_peg_grasped") ? 1.0 : ShapedReward(5 * flags.Number("tcp_to_peg_dist"));
  return flags.Number("axis_dot_z") +
         ShapedReward(5 * std::abs(flags.Number("peg_z") - kHalfLength)) + reach / 5;
}

std::vector<NamedState> LiftPegUpright::PrivilegedState(const sim::World& world) const {
  return {{"obj_pose", PoseVector(world.ActorPose(peg_))}};
}

std::unique_ptr<Expert> LiftPegUpright::MakeExpert() const {
  return std::make_unique<LiftPegUprightExpert>(*this);
}

}  // namespace mtp::tasks
