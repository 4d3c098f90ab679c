#include "tasks/roll_ball/roll_ball.h"

#include "common/error.h"
#include "tasks/roll_ball/expert.h"

namespace mtp::tasks {

RollBall::RollBall()
    : Task({"RollBall", 80, 30.0, MakeCamera({-0.1, 0.9, 0.3}, {0, 0, 0}, 128, M_PI / 2),
            MakeCamera({-0.6, 1.3, 0.8}, {0, 0.13, 0}, 512, 1.0)}) {}

sim::Pose RollBall::Base() {
  sim::Pose p;
  p.p = Eigen::Vector3d(-0.1, 1.0, 0);
  p.q = Eigen::Quaterniond(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()));
  return p;
}

void RollBall::Load(sim::World& world) {
  sim::ActorSpec ball;
  ball.name = "ball";
  ball.shape.type = sim::ShapeType::kSphere;
  ball.shape.size = Eigen::Vector3d(kRadius, 0, 0);
  ball.color = sim::Color{0.f, 0.2f, 0.8f, 1.f};
  ball.pose.p = Eigen::Vector3d(0, 0.6, kRadius);
  ball_ = world.AddActor(ball);
  goal_ = world.AddActor(GoalMarkerSpec("goal_region", kGoalRadius));
}

void RollBall::Initialize(sim::World& world, std::mt19937_64& rng) {
  InitializeRobot(world, rng, Base());
  sim::Pose ball;
  ball.p = Eigen::Vector3d(Uniform(rng, -0.4, 0.2), Uniform(rng, 0.5, 0.7), kRadius);
  sim::Pose goal;
  goal.p = Eigen::Vector3d(Uniform(rng, -0.4, 0.2), Uniform(rng, -0.9, -0.7), 0.001);
  world.SetActorPose(ball_, ball);
  world.SetActorPose(goal_, goal);
  reached_ = false;
}

Eigen::Vector3d RollBall::HitPoint(const sim::World& world) const {
  const Eigen::Vector3d ball = world.ActorPose(ball_).p;
  const Eigen::Vector3d goal = world.ActorPose(goal_).p;
  return ball + (ball - goal).normalized() * (kRadius + 0.05);
}

Flags RollBall::Evaluate(const sim::World& world) const {
  const Eigen::Vector3d ball = world.ActorPose(ball_).p;
  const Eigen::Vector3d goal = world.ActorPose(goal_).p;
  const double d_goal = (ball.head<2>() - goal.head<2>()).norm();
  const double d_hit = (HitPoint(world) - world.robot().tcp_pose().p).norm();
  Flags f;
  f.SetBool("success", d_goal < kGoalRadius);
  f.SetBool("reached", reached_ || d_hit < 0.04);
  f.SetNumber("ball_to_goal_dist", d_goal);
  f.SetNumber("tcp_to_hit_dist", d_hit);
  return f;
}

void RollBall::Update(const sim::World& /*world*/, const Flags& flags) {
  reached_ = flags.Bool("reached");
}

double RollBall::DenseReward(const Flags& flags) const {
  if (flags.success()) return max_reward();
  const double reached = flags.Bool("reached") ? 1.0 : 0.0;
  return 20 * ShapedReward(flags.Number("ball_to_goal_dist")) * reached +
         ShapedReward(2 * flags.Number("tcp_to_hit_dist")) * (1 - reached) + reached;
}

std::vector<NamedState> RollBall::PrivilegedState(const sim::World& world) const {
  const sim::Pose ball = world.ActorPose(ball_);
  const Eigen::Vector3d goal = world.ActorPose(goal_).p;
  const Eigen::Vector3d tcp = world.robot().tcp_pose().p;
  Eigen::VectorXd vel(6);
  vel << world.ActorLinearVelocity(ball_), world.ActorAngularVelocity(ball_);
  return {{"goal_pos", goal},
          {"ball_pose", PoseVector(ball)},
          {"ball_vel", vel},
          {"tcp_to_ball_pos", ball.p - tcp},
          {"ball_to_goal_pos", goal.head<2>() - ball.p.head<2>()}};
}

std::optional<Eigen::Vector3d> RollBall::Goal(const sim::World& world) const {
  return world.ActorPose(goal_).p;
}

void RollBall::SetEpisodeState(const std::vector<double>& state) {
  if (state.size() != 1)
    throw InputError(Msg("RollBall episode state must have 1 value, got ", state.size()));
  reached_ = state[0] != 0.0;
}

std::unique_ptr<Expert> RollBall::MakeExpert() const {
  return std::make_unique<RollBallExpert>(*this);
}

}  // namespace mtp::tasks
