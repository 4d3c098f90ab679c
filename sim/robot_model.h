// A robot description read from a URDF (urdfdom), independent of Bullet and KDL: the link tree,
// the 9 driven joints in the order of sim/robot.h, inertials, visual and collision geometry
// (with mesh paths resolved to files), the TCP. The Bullet articulation and the KDL model are both
// built from this one parse, so they cannot disagree about the structure.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "sim/types.h"

namespace mtp::sim {

enum class JointKind { kFixed, kRevolute, kPrismatic };

struct CollisionGeom {
  Shape shape;  // kBox / kSphere / kCylinder / kMesh (mesh: convex hull of the file's vertices)
  Pose local;   // in the link frame
};

struct RobotLinkModel {
  std::string name;
  int parent = -1;         // parent link index, -1 for the root
  std::string joint_name;  // joint connecting parent -> this link ("" for the root)
  JointKind joint = JointKind::kFixed;
  Eigen::Isometry3d joint_origin = Eigen::Isometry3d::Identity();  // child frame in parent frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();                 // in this link's frame
  double lower = 0, upper = 0;                                     // joint limits (rad or m)
  double mass = 0;                                                 // kg (0 = no <inertial>)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();                   // in this link's frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();               // about com, link-frame axes
  std::vector<VisualGeom> visuals;
  std::vector<CollisionGeom> collisions;
};

struct RobotModel {
  std::string source;                 // file path (for messages)
  std::string xml;                    // URDF text (KDL parses the same text)
  std::vector<RobotLinkModel> links;  // root first, every parent before its children
  std::array<int, 9> dof_links{};     // link index whose parent joint is dof i (arm 1..7, fingers)
  int hand_link = -1;
  int left_finger_link = -1;
  int right_finger_link = -1;
  int tcp_link = -1;  // link the TCP is rigidly attached to
  Eigen::Isometry3d tcp_offset = Eigen::Isometry3d::Identity();  // TCP in tcp_link's frame
  std::vector<std::string> warnings;  // e.g. mesh files that could not be found

  int FindLink(const std::string& name) const;  // -1 if absent
};

// Parses a URDF file. Throws InputError naming the file and the problem (unreadable is
// SystemError) if it is not a valid URDF or does not describe a 7-dof arm with two prismatic
// fingers. Mesh references (package://, file://, relative) are resolved against the file's folder
// and its parents; missing meshes are dropped with a warning.
RobotModel LoadRobotModel(const std::string& path);
// Same from URDF text; `source` names it in messages, `base_dir` resolves relative meshes.
RobotModel ParseRobotModel(const std::string& xml, const std::string& source,
                           const std::string& base_dir);

}  // namespace mtp::sim
