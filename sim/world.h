// The Bullet physics world: table, ground, a Franka Panda and the task's objects (actors).
// Model vs state as MuJoCo's model/data: everything is built and every id resolved at set-up;
// the step loop does no string look-ups. Episode state is a WorldState that can be saved and
// restored exactly.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "sim/robot.h"
#include "sim/scene.h"
#include "sim/types.h"
#include "sim/world_config.h"

namespace mtp {
class ConfigFields;
}

namespace mtp::sim {

enum class BodyType { kDynamic, kStatic, kKinematic, kVisualOnly };

// A rigid object to add to the world. Collision shape: box, sphere, capsule, cylinder or mesh
// (convex hull). Visuals default to the collision shape in `color` when `visuals` is empty.
struct ActorSpec {
  std::string name;
  BodyType type = BodyType::kDynamic;
  Shape shape;
  std::vector<VisualGeom> visuals;
  Color color;
  double density = 1000.0;  // kg/m^3; mass = density * volume
  double friction = 0.3;
  double restitution = 0.0;
  Pose pose;  // initial pose
};

using ActorId = int;

// One contact point between two bodies after the last physics step.
struct ContactPoint {
  Eigen::Vector3d position_world;
  Eigen::Vector3d normal_on_b;  // world frame, pointing from b towards a
  double normal_force = 0.0;    // N (impulse / dt)
};

// Full world state in ManiSkill's env_states layout: each actor 13 values (position, quaternion
// wxyz, linear velocity, angular velocity); the articulation 31 values (root pose 7, root
// velocity 6, qpos 9, qvel 9). `drive_targets` (9) completes the state for exact replay.
struct WorldState {
  std::vector<std::array<double, 13>> actors;  // in ActorId order
  std::array<double, 31> robot{};
  std::array<double, 9> drive_targets{};
  // Beyond ManiSkill's layout: the drives' last impulses (N s), which warm-start the next solve.
  // Zero (as in a state rebuilt from ManiSkill's layout) means a cold start; exact replay needs
  // the values.
  std::array<double, 9> drive_impulses{};
  bool operator==(const WorldState& o) const {
    return actors == o.actors && robot == o.robot && drive_targets == o.drive_targets &&
           drive_impulses == o.drive_impulses;
  }
};

class World {
 public:
  explicit World(const WorldConfig& config = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const WorldConfig& config() const;

  // Adds an actor (set-up time only, before stepping). Throws InputError on a bad spec
  // (duplicate name, non-positive size, unreadable mesh).
  ActorId AddActor(const ActorSpec& spec);
  // Set-up-time lookup; throws InputError listing known names if absent.
  ActorId FindActor(const std::string& name) const;
  int num_actors() const;
  const std::string& actor_name(ActorId id) const;
  double actor_mass(ActorId id) const;

  Pose ActorPose(ActorId id) const;
  Eigen::Vector3d ActorLinearVelocity(ActorId id) const;
  Eigen::Vector3d ActorAngularVelocity(ActorId id) const;
  // Teleports the actor (and zeroes or sets its velocity); wakes it up.
  void SetActorPose(ActorId id, const Pose& pose);
  void SetActorVelocity(ActorId id, const Eigen::Vector3d& linear, const Eigen::Vector3d& angular);

  Robot& robot();
  const Robot& robot() const;

  // One physics step of 1/sim_freq seconds with the current drive targets.
  void StepPhysics();
  // One control step: control_substeps physics steps (the caller sets drive targets first,
  // normally through a Controller).
  void StepControl();
  double time() const;  // simulated seconds since construction / last SetState

  // Exact save/restore. After SetState the world behaves as a freshly built world put in that
  // state (contact caches cleared), so restore + same actions = bit-identical stream.
  WorldState GetState() const;
  void SetState(const WorldState& state);

  // Contacts between an actor and a robot link after the last step (for grasp tests).
  std::vector<ContactPoint> ContactsActorLink(ActorId actor, int link_index) const;
  // Whether the actor touches any robot link after the last step.
  bool ActorTouchesRobot(ActorId actor) const;

  // The render scene (built once; includes table, ground, robot links, actors, visual-only
  // actors) and per-frame poses in the same order.
  const SceneDescription& scene() const;
  void ScenePosesInto(ScenePoses* poses) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mtp::sim
