// The physics world's settings (sim::World), apart from the world itself and header only: the
// training code, which links no Bullet, carries them in its config (the world its
// demonstrations were made in) and the datasets record them.
#pragma once

#include <cmath>
#include <string>

#include "common/config.h"
#include "common/config_fields.h"

namespace mtp::sim {

// Physics configuration. Defaults are ManiSkill's rates and the contact settings chosen for the
// tasks' cubes of half-size 2 cm (docs/physics.md, "Contacts and solver").
struct WorldConfig {
  double sim_freq = 100.0;    // Hz, physics step
  int control_substeps = 5;   // physics steps per control step (20 Hz control)
  int internal_substeps = 1;  // Bullet substeps inside one physics step, if contacts need it
  int solver_iterations = 50;
  double contact_margin = 0.001;  // m, collision margin for convex shapes
  double gravity = -9.81;
  double default_friction = 0.3;
  double default_restitution = 0.0;
  // The robot: the Panda with the Franka Hand's finger colliders (docs/physics.md, "The grip").
  // "" = assets/robots/panda/panda.urdf (one box per finger); relative: from the working folder
  // if it exists there, else from the repository root.
  std::string robot_urdf = "assets/robots/panda/panda_franka_fingers.urdf";
  // Robot drive and contact details (docs/physics.md).
  double drive_stiffness = 1000.0;   // N m/rad (N/m for the fingers), ManiSkill's Panda
  double drive_damping = 100.0;      // N m s/rad
  double drive_force_limit = 100.0;  // N m (N)
  double finger_friction = 2.0;      // friction of the finger links (ManiSkill's finger pads)
  // Torsional friction of the finger pads (docs/physics.md, "The grip"): the radius (m) of the
  // contact patch whose friction resists spinning about the contact normal, as PhysX's torsional
  // patch radius. 0.02 = twice the radius a grasped peg needs not to swing; at ManiSkill's 0.1
  // (configs/world/maniskill_grip.yaml) 50 solver iterations do not converge and a cube the
  // closed gripper pushes rolls. 0 = none.
  double finger_patch_radius = 0.02;
  bool robot_self_collision = false;  // non-adjacent robot links collide (adjacent never do)
  void Validate() const;              // throws InputError naming the bad field
  void Describe(ConfigFields* f);     // its fields for YAML (common/config_fields.h)
};

inline void WorldConfig::Describe(ConfigFields* f) {
  f->Add("sim_freq", &sim_freq);
  f->Add("control_substeps", &control_substeps);
  f->Add("internal_substeps", &internal_substeps);
  f->Add("solver_iterations", &solver_iterations);
  f->Add("contact_margin", &contact_margin);
  f->Add("gravity", &gravity);
  f->Add("default_friction", &default_friction);
  f->Add("default_restitution", &default_restitution);
  f->Add("robot_urdf", &robot_urdf);
  f->Add("drive_stiffness", &drive_stiffness);
  f->Add("drive_damping", &drive_damping);
  f->Add("drive_force_limit", &drive_force_limit);
  f->Add("finger_friction", &finger_friction);
  f->Add("finger_patch_radius", &finger_patch_radius);
  f->Add("robot_self_collision", &robot_self_collision);
}

inline void WorldConfig::Validate() const {
  Require(sim_freq > 0 && std::isfinite(sim_freq), "world.sim_freq", "> 0", sim_freq);
  Require(control_substeps >= 1, "world.control_substeps", ">= 1", control_substeps);
  Require(internal_substeps >= 1 && internal_substeps <= 100, "world.internal_substeps",
          "in [1, 100]", internal_substeps);
  Require(solver_iterations >= 1 && solver_iterations <= 10000, "world.solver_iterations",
          "in [1, 10000]", solver_iterations);
  Require(contact_margin > 0 && contact_margin <= 0.01, "world.contact_margin", "in (0, 0.01] m",
          contact_margin);
  Require(std::isfinite(gravity), "world.gravity", "finite", gravity);
  Require(default_friction >= 0, "world.default_friction", ">= 0", default_friction);
  Require(default_restitution >= 0 && default_restitution <= 1, "world.default_restitution",
          "in [0, 1]", default_restitution);
  Require(drive_stiffness >= 0, "world.drive_stiffness", ">= 0", drive_stiffness);
  Require(drive_damping >= 0, "world.drive_damping", ">= 0", drive_damping);
  Require(drive_stiffness + drive_damping > 0, "world.drive_damping", "> 0 when stiffness is 0",
          drive_damping);
  Require(drive_force_limit > 0, "world.drive_force_limit", "> 0", drive_force_limit);
  Require(finger_friction >= 0, "world.finger_friction", ">= 0", finger_friction);
  Require(finger_patch_radius >= 0 && finger_patch_radius <= 1, "world.finger_patch_radius",
          "in [0, 1] m", finger_patch_radius);
}

// The world a stored file (a dataset's physics_yaml, a checkpoint's or record's policy config)
// means by the keys it lacks, having been written before they existed: the world as it was then.
// A change of WorldConfig's defaults (or a new field whose default changes the behaviour) must set
// the old values here, so that files made before it are still read as what they are. Files have
// recorded every field since before the grip (torsional fingers, Franka finger colliders) became
// the default; the ones without them are of the simple fingers (configs/world/simple_fingers.yaml).
inline WorldConfig StoredWorldDefaults() {
  WorldConfig world;
  world.robot_urdf = "";
  world.finger_patch_radius = 0.0;
  return world;
}

// A world read back from a file a run wrote (see StoredWorldDefaults); InputError naming `where`
// for unknown keys or bad values.
inline WorldConfig ReadStoredWorld(const std::string& yaml_text, const std::string& where) {
  WorldConfig world = StoredWorldDefaults();
  ApplyYaml(ParseYamlText(yaml_text, where), &world, where);
  world.Validate();
  return world;
}

// Whether two settings give the same world (every field equal).
inline bool SameWorld(const WorldConfig& a, const WorldConfig& b) {
  return ToYamlText(a) == ToYamlText(b);
}

// The fields in which `a` differs from `b`, "key a_value vs b_value" (with `with_b`) or
// "key a_value", joined by ", ".
inline std::string WorldDifference(const WorldConfig& a, const WorldConfig& b, bool with_b = true) {
  const auto fa = FlattenConfig(a), fb = FlattenConfig(b);
  std::string out;
  for (const auto& [key, value] : fa) {
    const auto it = fb.find(key);
    if (it != fb.end() && it->second == value) continue;
    out += (out.empty() ? "" : ", ") + key + " " + value;
    if (with_b) out += " vs " + (it == fb.end() ? std::string("?") : it->second);
  }
  return out;
}

// "default", or the fields in which `world` differs from WorldConfig{}, "key value" joined by
// ", " (for tables and logs).
inline std::string WorldLabel(const WorldConfig& world) {
  const std::string diff = WorldDifference(world, WorldConfig{}, false);
  return diff.empty() ? "default" : diff;
}

}  // namespace mtp::sim
