#include "tasks/roll_ball/expert.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "tasks/expert_plan.h"
#include "tasks/expert_util.h"

namespace mtp::tasks {

namespace {
// Closed Panda fingers (assets/robots/panda/panda.urdf): together 0.03 wide along hand y,
// 0.02 thick along hand x.
constexpr double kFingerHalfWidth = 0.015;
constexpr double kFingerHalfThickness = 0.01;
// Below this angle between face normal and strike direction the face centre is used.
constexpr double kMinEdgeAngle = 0.02;
// Outgoing ball angle vs contact-normal angle of an edge strike, fitted over 400 seeds with the
// lateral tracking below: out = sign(theta) * kEdgeBias + kEdgeSlope * theta (residual sd
// ~0.025 rad). The expert inverts it.
constexpr double kEdgeBias = 0.017;
constexpr double kEdgeSlope = 1.04;
// The same maps under a grip with finger torsional friction (configs/world/maniskill_grip.yaml),
// fitted over seeds 0..199 there: edge bias -0.0125, slope 1.045 (residual sd 0.044 rad, twice
// the default grip's), push slope 0.64 (sd 0.029; the push map is not linear there: it
// saturates beyond |theta| ~ 0.2).
constexpr double kTorsionEdgeBias = -0.0125;
constexpr double kTorsionEdgeSlope = 1.045;
constexpr double kTorsionPushSlope = 0.64;
// A finger that is still accelerating when it meets the ball scatters its direction most
// (measured residual sd by run-up: 0.02 rad for >= 7.5 cm, 0.015 for pushes that start within
// 2 cm, 0.047 rad for 4-6 cm). Run-ups the base shortens below kMinRunUp become pushes from
// kPushGap behind the contact point, whose map is out = kPushSlope * theta.
constexpr double kMinRunUp = 0.065;
constexpr double kPushGap = 0.01;
constexpr double kPushSlope = 1.08;
// Lateral tracking during the run-up (per step, of the lateral error and of its running sum).
// Moving at full speed the arm drifts 2-4 mm sideways (depending on where it is), which
// proportional correction alone does not remove; 1 mm of lateral error at contact turns the
// ball by ~0.02 rad.
constexpr double kLateralGain = 2.0;
constexpr double kLateralIntegralGain = 2.0;
// The first strike step, from rest, kicks the TCP 4-6 mm sideways at full command; at 0.6 of
// it the kick is small enough for the short run-ups near the base (measured: 89% -> 94% on
// seeds 1000..1199).
constexpr double kFirstStepSpeed = 0.6;
// Approach: gain on the remaining distance, and the tolerances that end the moves (m).
constexpr double kAboveGain = 1.5;
constexpr double kAboveTol = 0.02;
constexpr double kAroundTol = 0.02;
constexpr double kStartAlongTol = 0.015;
constexpr double kStartLatTol = 0.004;

// The run-up start keeps at least this xy distance from the robot base (m): closer, the arm's
// IK stalls at table height.
constexpr double kMinBaseDistance = 0.3;
// Run-up starts closer than this to the base (m) are reached by the detour at strike height.
constexpr double kDetourBaseDistance = 0.34;
// Strikes PlanAim tries in its copy of the world before it keeps the one that came nearest.
constexpr int kPlanAttempts = 8;
// The fastest strike (m per control step): pd_ee_delta_pos's bound on a step.
constexpr double kMaxStrikeSpeed = 0.1;

// A strike PlanAim tried that moved the ball: its aim offset and the miss it gave (rad,
// counter-clockwise from the goal direction, seen from the ball's start).
struct AimTry {
  double offset, miss;
};

// The next aim offset from the tries so far (miss = outgoing angle - goal angle, rad): where
// the misses change sign, the linear interpolation between the nearest try on either side (the
// map is monotonic but not linear, and not smooth near the edge/face switch); otherwise a
// secant step through the last two tries (slope kept within [0.3, 3]), or the first miss
// taken 1:1.
double NextAimOffset(const std::vector<AimTry>& tries) {
  const AimTry* below = nullptr;  // the try with the smallest negative miss
  const AimTry* above = nullptr;  // ... positive miss
  for (const AimTry& t : tries) {
    if (t.miss < 0 && (below == nullptr || t.miss > below->miss)) below = &t;
    if (t.miss >= 0 && (above == nullptr || t.miss < above->miss)) above = &t;
  }
  if (below != nullptr && above != nullptr)
    return below->offset +
           (above->offset - below->offset) * (-below->miss) / (above->miss - below->miss);
  const AimTry& last = tries.back();
  double slope = 1.0;
  if (tries.size() >= 2) {
    const AimTry& prev = tries[tries.size() - 2];
    if (std::abs(last.offset - prev.offset) > 1e-6)
      slope = std::clamp((last.miss - prev.miss) / (last.offset - prev.offset), 0.3, 3.0);
  }
  return last.offset - last.miss / slope;
}
}  // namespace

void RollBallExpert::Reset(const sim::World& world, std::mt19937_64& rng) {
  phase_ = Phase::kAbove;
  const bool torsion = world.config().finger_patch_radius > 0;
  edge_bias_ = torsion ? kTorsionEdgeBias : kEdgeBias;
  edge_slope_ = torsion ? kTorsionEdgeSlope : kEdgeSlope;
  push_slope_ = torsion ? kTorsionPushSlope : kPushSlope;
  phase_steps_ = 0;
  detour_ = false;
  around_done_ = false;
  side_ = 0;
  push_ = false;
  lateral_sum_.setZero();
  // The finger reaches ~0.035-0.04 m per step after 2-3 steps: shorter run-ups push the ball
  // while still accelerating and scatter its direction (measured: 0.05 -> 70%, 0.08 -> 90%).
  run_up_ = Uniform(rng, 0.075, 0.085);
  approach_height_ = Uniform(rng, 0.08, 0.085);
  strike_z_ = Uniform(rng, 0.038, 0.045);
  strike_speed_ = Uniform(rng, 0.09, 0.1);
  aim_offset_ = 0.0;
  if (torsion) PlanAim(world);
}

void RollBallExpert::PlanAim(const sim::World& world) {
  PlanningEnv plan(task_, world);
  const Eigen::Vector2d ball0 = world.ActorPose(task_.ball()).p.head<2>();
  const Eigen::Vector2d goal = world.ActorPose(task_.goal()).p.head<2>();
  const Eigen::Vector2d to_goal = goal - ball0;
  std::vector<AimTry> tries;
  double offset = 0.0;
  double best_d = INFINITY;  // without a success, the try that came nearest is kept
  for (int attempt = 0; attempt < kPlanAttempts; ++attempt) {
    RollBallExpert trial = *this;
    trial.aim_offset_ = offset;
    plan.SyncFrom(task_, world);
    Eigen::Vector2d nearest = ball0;  // the ball where it came nearest the goal
    double nearest_d = to_goal.norm();
    bool success = false;
    for (int step = 0; step < plan.max_episode_steps() && !success; ++step) {
      success = plan.Step(trial.Act(plan.world())).success;
      const Eigen::Vector2d b = plan.world().ActorPose(task_.ball()).p.head<2>();
      if ((b - goal).norm() < nearest_d) {
        nearest_d = (b - goal).norm();
        nearest = b;
      }
    }
    if (success || nearest_d < best_d) {
      best_d = nearest_d;
      aim_offset_ = offset;
      plan_speed_ = strike_speed_;
    }
    if (success) break;
    const Eigen::Vector2d went = nearest - ball0;
    if (went.norm() < 0.05) {
      // This aim never moved the ball (the strike path stalled): halfway back to the last aim
      // that did, or give up if none did.
      if (tries.empty()) break;
      offset = 0.5 * (offset + tries.back().offset);
      continue;
    }
    // A ball that stops short of the goal needs the fastest strike the action allows.
    if (went.dot(to_goal.normalized()) < to_goal.norm() - 0.5 * RollBall::kGoalRadius)
      strike_speed_ = kMaxStrikeSpeed;
    tries.push_back(
        {offset, std::atan2(to_goal.x() * went.y() - to_goal.y() * went.x(), to_goal.dot(went))});
    offset = NextAimOffset(tries);
  }
  strike_speed_ = plan_speed_;
}

void RollBallExpert::StrikeGeometry(const sim::World& world, Eigen::Vector2d* contact_tcp,
                                    Eigen::Vector2d* dir) const {
  const Eigen::Vector2d ball = world.ActorPose(task_.ball()).p.head<2>();
  const Eigen::Vector2d goal = world.ActorPose(task_.goal()).p.head<2>();
  const Eigen::Vector2d to_goal = (goal - ball).normalized();
  // Front-face normal: the hand x axis in the table plane, the side facing the strike.
  const Eigen::Vector3d hx = world.robot().tcp_pose().q * Eigen::Vector3d::UnitX();
  Eigen::Vector2d n = hx.head<2>().normalized();
  if (n.dot(to_goal) < 0) n = -n;
  const Eigen::Vector2d t(-n.y(), n.x());
  // The ball leaves an edge hit deflected a little further than the contact normal (the finger
  // drags it sideways by friction): aim through the inverse of the measured map.
  const double theta_goal =
      std::atan2(n.x() * to_goal.y() - n.y() * to_goal.x(), n.dot(to_goal)) + aim_offset_;
  const double theta =
      push_ ? theta_goal / push_slope_
            : std::copysign(std::max(std::abs(theta_goal) - edge_bias_, 0.0) / edge_slope_,
                            theta_goal);
  const Eigen::Vector2d d = std::cos(theta) * n + std::sin(theta) * t;
  const double r = RollBall::kRadius;
  if (std::abs(theta) < kMinEdgeAngle) {
    // The face, at a point that slides from the centre to the edge as |theta| grows (a jump
    // between the two would make the target flip when theta hovers near the threshold).
    *contact_tcp =
        ball - n * (r + kFingerHalfThickness) - (theta / kMinEdgeAngle) * kFingerHalfWidth * t;
  } else {
    const Eigen::Vector2d edge = ball - d * r;
    const double side = theta > 0 ? 1.0 : -1.0;
    *contact_tcp = edge - n * kFingerHalfThickness - side * kFingerHalfWidth * t;
  }
  *dir = d;
}

Eigen::VectorXd RollBallExpert::Act(const sim::World& world) {
  const Eigen::Vector3d tcp = world.robot().tcp_pose().p;
  ++phase_steps_;
  auto next = [&](Phase p) {
    phase_ = p;
    phase_steps_ = 0;
  };
  Eigen::Vector3d arm = Eigen::Vector3d::Zero();
  if (phase_ != Phase::kStrike && phase_ != Phase::kStop)
    StrikeGeometry(world, &contact_tcp_, &strike_dir_);
  Eigen::Vector2d start = contact_tcp_ - strike_dir_ * run_up_;
  {
    const Eigen::Vector2d base = world.robot().base_pose().p.head<2>();
    double r = run_up_;
    for (; r > 0.005 && (start - base).norm() < kMinBaseDistance; r -= 0.005)
      start = contact_tcp_ - strike_dir_ * r;
    // A run-up the base cuts short of kMinRunUp becomes a push from just behind the ball
    // (latched, so that the aim map does not switch back and forth).
    if (phase_ != Phase::kStrike && phase_ != Phase::kStop && r < kMinRunUp) push_ = true;
    if (push_) start = contact_tcp_ - strike_dir_ * std::min(r, kPushGap);
  }
  switch (phase_) {
    case Phase::kAbove: {
      // Just above the ball's top (the arm cannot reach high points this close to its base).
      Eigen::Vector3d target(start.x(), start.y(), approach_height_);
      const Eigen::Vector2d base = world.robot().base_pose().p.head<2>();
      const Eigen::Vector3d ball = world.ActorPose(task_.ball()).p;
      const Eigen::Vector2d side(-strike_dir_.y(), strike_dir_.x());
      // The detour's way-round point beside and behind the ball, on side s (+1 / -1).
      auto way_round = [&](double s) {
        return Eigen::Vector2d(ball.head<2>() + s * side * 0.09 - strike_dir_ * 0.07);
      };
      // The side is chosen once (recomputed each step it can flip for balls straight ahead):
      // the one whose way round stays further from the base.
      if (side_ == 0)
        side_ = (way_round(1) - base).norm() >= (way_round(-1) - base).norm() ? 1.0 : -1.0;
      const double s = side_;
      // Near the base the TCP stalls above z ~ 0.06 (measured: within ~0.32 m of the base), so
      // there it goes down beside the ball, further from the base, and comes round at strike
      // height through a point beside and behind the ball.
      detour_ = (start - base).norm() < kDetourBaseDistance;
      if (detour_) {
        const Eigen::Vector2d beside = ball.head<2>() + s * side * 0.1 + strike_dir_ * 0.03;
        target = Eigen::Vector3d(beside.x(), beside.y(), approach_height_);
        waypoint_ = way_round(s);
      }
      arm = DeltaPosAction(world, kAboveGain * (target - tcp), 0.1);
      if ((tcp - target).head<2>().norm() < kAboveTol) next(Phase::kDescend);
      break;
    }
    case Phase::kAround: {
      const Eigen::Vector3d target(waypoint_.x(), waypoint_.y(), strike_z_);
      arm = DeltaPosAction(world, 1.5 * (target - tcp), 0.1);
      if ((tcp - target).norm() < kAroundTol) next(Phase::kDescend);
      break;
    }
    case Phase::kDescend: {
      if (detour_ && !around_done_) {
        // Straight down beside the ball, then round it.
        const Eigen::Vector3d down(tcp.x(), tcp.y(), strike_z_);
        arm = DeltaPosAction(world, 1.5 * (down - tcp), 0.1);
        if (std::abs(tcp.z() - strike_z_) < 0.006) {
          around_done_ = true;
          next(Phase::kAround);
        }
        break;
      }
      const Eigen::Vector3d target(start.x(), start.y(), strike_z_);
      arm = DeltaPosAction(world, 1.5 * (target - tcp), 0.1);
      // The run-up's PI tracking removes the lateral error; what counts here is height and a
      // small lateral error.
      const Eigen::Vector3d e = tcp - target;
      const double e_along = e.head<2>().dot(strike_dir_);
      const double e_lat = (e.head<2>() - e_along * strike_dir_).norm();
      if (std::abs(e_along) < kStartAlongTol && e_lat < kStartLatTol && std::abs(e.z()) < 0.004)
        next(Phase::kStrike);
      break;
    }
    case Phase::kStrike: {
      // Along the line: commanded advance; across it: correct the lateral error (PI).
      const Eigen::Vector2d rel = tcp.head<2>() - contact_tcp_;
      const double along = rel.dot(strike_dir_);
      const Eigen::Vector2d lateral = rel - along * strike_dir_;
      lateral_sum_ += lateral;
      const double speed = (phase_steps_ == 1 ? kFirstStepSpeed : 1.0) * strike_speed_;
      const Eigen::Vector2d step =
          strike_dir_ * speed - kLateralGain * lateral - kLateralIntegralGain * lateral_sum_;
      arm = DeltaPosAction(world, Eigen::Vector3d(step.x(), step.y(), strike_z_ - tcp.z()), 0.1);
      if (along > 0.03) next(Phase::kStop);
      break;
    }
    case Phase::kStop:
      arm = MoveToward(world, Eigen::Vector3d(tcp.x(), tcp.y(), approach_height_), 0.02);
      break;
  }
  return MakeAction(arm, kGripperClosedAction);
}

}  // namespace mtp::tasks
