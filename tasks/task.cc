#include "tasks/task.h"

#include <Eigen/Geometry>
#include <cmath>

#include "common/error.h"
#include "sim/robot.h"

namespace mtp::tasks {

void Flags::SetBool(const std::string& name, bool value) {
  for (auto& f : items_) {
    if (f.name == name) {
      f.value = value ? 1.0 : 0.0;
      f.is_bool = true;
      return;
    }
  }
  items_.push_back({name, value ? 1.0 : 0.0, true});
}

void Flags::SetNumber(const std::string& name, double value) {
  for (auto& f : items_) {
    if (f.name == name) {
      f.value = value;
      f.is_bool = false;
      return;
    }
  }
  items_.push_back({name, value, false});
}

const Flag* Flags::Find(const std::string& name) const {
  for (const auto& f : items_)
    if (f.name == name) return &f;
  return nullptr;
}

bool Flags::Has(const std::string& name) const { return Find(name) != nullptr; }

bool Flags::Bool(const std::string& name) const {
  const Flag* f = Find(name);
  MTP_CHECK(f != nullptr && f->is_bool, "no boolean flag '", name, "'");
  return f->value != 0.0;
}

double Flags::Number(const std::string& name) const {
  const Flag* f = Find(name);
  MTP_CHECK(f != nullptr && !f->is_bool, "no numeric flag '", name, "'");
  return f->value;
}

nlohmann::json Flags::ToJson() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& f : items_) {
    if (f.is_bool)
      j[f.name] = f.value != 0.0;
    else
      j[f.name] = f.value;
  }
  return j;
}

void InitializeRobot(sim::World& world, std::mt19937_64& rng, const sim::Pose& base) {
  std::normal_distribution<double> noise(0.0, 0.02);
  Eigen::VectorXd q = sim::RestQpos();
  for (int i = 0; i < sim::Robot::kArmDof; ++i) q[i] += noise(rng);
  world.robot().SetBasePose(base);
  world.robot().SetQpos(q);
}

namespace {
// Total contact force that `actor` exerts on a robot link, as a world vector.
// ContactPoint::normal_on_b points from b (the link) towards a (the actor), so the force on the
// link from the actor is -normal_on_b * normal_force.
Eigen::Vector3d ForceOnLink(const sim::World& world, sim::ActorId actor, int link) {
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  for (const auto& c : world.ContactsActorLink(actor, link)) f -= c.normal_on_b * c.normal_force;
  return f;
}

bool FingerFlag(const Eigen::Vector3d& force, const Eigen::Vector3d& opening_dir, double min_force,
                double max_angle_deg) {
  const double n = force.norm();
  if (n < min_force) return false;
  const double c = std::clamp(force.dot(opening_dir) / (n * opening_dir.norm()), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI <= max_angle_deg;
}
}  // namespace

bool IsGrasping(const sim::World& world, sim::ActorId actor, double min_force,
                double max_angle_deg) {
  const sim::Robot& robot = world.robot();
  const int left = robot.left_finger_link();
  const int right = robot.right_finger_link();
  // The object pushes each finger outwards, along that finger's opening direction: +y of the
  // left finger frame, -y of the right finger frame (Franka's finger joint axes).
  const Eigen::Vector3d left_open = robot.LinkPose(left).q * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d right_open = -(robot.LinkPose(right).q * Eigen::Vector3d::UnitY());
  return FingerFlag(ForceOnLink(world, actor, left), left_open, min_force, max_angle_deg) &&
         FingerFlag(ForceOnLink(world, actor, right), right_open, min_force, max_angle_deg);
}

bool IsRobotStatic(const sim::World& world, double threshold) {
  const Eigen::VectorXd qv = world.robot().qvel();
  for (int i = 0; i < sim::Robot::kArmDof; ++i)
    if (std::abs(qv[i]) > threshold) return false;
  return true;
}

sim::ActorSpec GoalMarkerSpec(const std::string& name, double radius) {
  sim::ActorSpec s;
  s.name = name;
  s.type = sim::BodyType::kVisualOnly;
  s.shape.type = sim::ShapeType::kTarget;
  s.shape.size = Eigen::Vector3d(radius, 0, 0);
  s.pose.p = Eigen::Vector3d(0, 0, 0.001);
  sim::VisualGeom v;
  v.shape = s.shape;
  v.color = sim::Color{194.f / 255, 19.f / 255, 22.f / 255, 1};
  s.visuals.push_back(v);
  return s;
}

sim::ActorSpec BoxSpec(const std::string& name, const Eigen::Vector3d& half, sim::Color color) {
  sim::ActorSpec s;
  s.name = name;
  s.type = sim::BodyType::kDynamic;
  s.shape.type = sim::ShapeType::kBox;
  s.shape.size = half;
  s.color = color;
  s.density = 1000.0;
  s.friction = 0.3;
  s.pose.p = Eigen::Vector3d(0, 0, half.z());
  return s;
}

sim::Color Rgb255(double r, double g, double b) {
  return sim::Color{static_cast<float>(r / 255), static_cast<float>(g / 255),
                    static_cast<float>(b / 255), 1.f};
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

double Yaw(const Eigen::Quaterniond& q) {
  const Eigen::Vector3d x = q * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

double WrapAngle(double a) {
  a = std::fmod(a + M_PI, 2 * M_PI);
  if (a <= 0) a += 2 * M_PI;
  return a - M_PI;
}

Eigen::VectorXd PoseVector(const sim::Pose& pose) {
  Eigen::VectorXd v(7);
  const auto a = pose.ToArray();
  for (int i = 0; i < 7; ++i) v[i] = a[i];
  return v;
}

sim::Camera MakeCamera(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, int size,
                       double fovy) {
  sim::Camera c;
  c.eye = eye;
  c.target = target;
  c.width = c.height = size;
  c.fovy = fovy;
  return c;
}

}  // namespace mtp::tasks
