#include "sim/robot_model.h"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "common/error.h"

namespace mtp::sim {
namespace {

namespace fs = std::filesystem;

// Collects urdfdom's console_bridge messages so that a parse failure becomes one InputError line
// instead of several lines on stderr.
class CapturingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!text_.empty()) text_ += "; ";
      text_ += text;
    }
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

Pose ToPose(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  return Pose{Eigen::Vector3d(p.position.x, p.position.y, p.position.z),
              Eigen::Quaterniond(w, x, y, z).normalized()};
}

// Resolves a URDF mesh reference to an existing file, or "" if none is found.
std::string ResolveMesh(const std::string& ref, const std::string& base_dir) {
  std::string rel = ref;
  std::string package;
  if (rel.rfind("file://", 0) == 0) {
    rel = rel.substr(7);
    return fs::exists(rel) ? rel : "";
  }
  if (rel.rfind("package://", 0) == 0) {
    rel = rel.substr(10);
    auto slash = rel.find('/');
    if (slash == std::string::npos) return "";
    package = rel.substr(0, slash);
    rel = rel.substr(slash + 1);
  }
  if (fs::path(rel).is_absolute()) return fs::exists(rel) ? rel : "";
  // Search the URDF's folder and up to four parents, for "<package>/<rel>" and "<rel>".
  fs::path dir = base_dir.empty() ? fs::path(".") : fs::path(base_dir);
  for (int up = 0; up < 5; ++up) {
    std::vector<fs::path> candidates;
    if (!package.empty()) {
      candidates.push_back(dir / package / rel);
      if (dir.filename() == package) candidates.push_back(dir / rel);
    }
    candidates.push_back(dir / rel);
    for (const auto& c : candidates) {
      std::error_code ec;
      if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c).string();
    }
    if (!dir.has_parent_path() || dir.parent_path() == dir) break;
    dir = dir.parent_path();
  }
  return "";
}

// Converts a urdf geometry; returns false (and a warning) if it cannot be used.
bool ToShape(const urdf::GeometrySharedPtr& g, const std::string& base_dir,
             const std::string& where, Shape* shape, std::vector<std::string>* warnings) {
  if (!g) return false;
  switch (g->type) {
    case urdf::Geometry::BOX: {
      auto* b = static_cast<urdf::Box*>(g.get());
      shape->type = ShapeType::kBox;
      shape->size = Eigen::Vector3d(b->dim.x, b->dim.y, b->dim.z) * 0.5;
      return true;
    }
    case urdf::Geometry::SPHERE: {
      auto* s = static_cast<urdf::Sphere*>(g.get());
      shape->type = ShapeType::kSphere;
      shape->size = Eigen::Vector3d(s->radius, s->radius, s->radius);
      return true;
    }
    case urdf::Geometry::CYLINDER: {
      auto* c = static_cast<urdf::Cylinder*>(g.get());
      shape->type = ShapeType::kCylinder;
      shape->size = Eigen::Vector3d(c->radius, c->length * 0.5, 0);
      return true;
    }
    case urdf::Geometry::MESH: {
      auto* m = static_cast<urdf::Mesh*>(g.get());
      std::string file = ResolveMesh(m->filename, base_dir);
      if (file.empty()) {
        warnings->push_back(Msg(where, ": mesh '", m->filename, "' not found, ignored"));
        return false;
      }
      shape->type = ShapeType::kMesh;
      shape->mesh_path = file;
      shape->size = Eigen::Vector3d(m->scale.x, m->scale.y, m->scale.z);
      return true;
    }
  }
  return false;
}

bool IsMovable(JointKind k) { return k != JointKind::kFixed; }

}  // namespace

int RobotModel::FindLink(const std::string& name) const {
  for (size_t i = 0; i < links.size(); ++i)
    if (links[i].name == name) return static_cast<int>(i);
  return -1;
}

RobotModel LoadRobotModel(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(Msg("robot URDF '", path, "': cannot open file"));
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseRobotModel(ss.str(), path, fs::path(path).parent_path().string());
}

RobotModel ParseRobotModel(const std::string& xml, const std::string& source,
                           const std::string& base_dir) {
  CapturingHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr urdf;
  try {
    urdf = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    console_bridge::restorePreviousOutputHandler();
    throw InputError(Msg("robot URDF '", source, "': ", e.what()));
  }
  console_bridge::restorePreviousOutputHandler();
  if (!urdf || !urdf->getRoot()) {
    throw InputError(Msg("robot URDF '", source, "' is malformed: ",
                         handler.text().empty() ? "urdfdom could not parse it" : handler.text()));
  }

  RobotModel model;
  model.source = source;
  model.xml = xml;
  // Depth-first, children in urdfdom's order, so every parent precedes its children.
  std::function<void(const urdf::LinkConstSharedPtr&, int)> visit =
      [&](const urdf::LinkConstSharedPtr& link, int parent) {
        RobotLinkModel l;
        l.name = link->name;
        l.parent = parent;
        if (auto j = link->parent_joint) {
          l.joint_name = j->name;
          l.joint_origin = ToPose(j->parent_to_joint_origin_transform).ToIsometry();
          l.axis = Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z);
          switch (j->type) {
            case urdf::Joint::FIXED:
              l.joint = JointKind::kFixed;
              break;
            case urdf::Joint::REVOLUTE:
              l.joint = JointKind::kRevolute;
              break;
            case urdf::Joint::CONTINUOUS:
              l.joint = JointKind::kRevolute;
              break;
            case urdf::Joint::PRISMATIC:
              l.joint = JointKind::kPrismatic;
              break;
            default:
              throw InputError(Msg("robot URDF '", source, "': joint '", j->name,
                                   "' has an unsupported type (floating/planar)"));
          }
          if (l.joint != JointKind::kFixed) {
            if (l.axis.norm() < 1e-9)
              throw InputError(
                  Msg("robot URDF '", source, "': joint '", j->name, "' has a zero axis"));
            l.axis.normalize();
            if (j->type == urdf::Joint::CONTINUOUS || !j->limits) {
              l.lower = -1e9;
              l.upper = 1e9;
            } else {
              l.lower = j->limits->lower;
              l.upper = j->limits->upper;
            }
          }
        }
        if (auto in = link->inertial) {
          l.mass = in->mass;
          Pose o = ToPose(in->origin);
          l.com = o.p;
          Eigen::Matrix3d i;
          i << in->ixx, in->ixy, in->ixz, in->ixy, in->iyy, in->iyz, in->ixz, in->iyz, in->izz;
          Eigen::Matrix3d r = o.q.toRotationMatrix();
          l.inertia = r * i * r.transpose();
        }
        for (const auto& v : link->visual_array) {
          VisualGeom g;
          if (!ToShape(v->geometry, base_dir, Msg("link '", link->name, "' visual"), &g.shape,
                       &model.warnings))
            continue;
          g.local = ToPose(v->origin);
          if (v->material) {
            const auto& c = v->material->color;
            g.color = Color{c.r, c.g, c.b, c.a};
          }
          l.visuals.push_back(g);
        }
        for (const auto& c : link->collision_array) {
          CollisionGeom g;
          if (!ToShape(c->geometry, base_dir, Msg("link '", link->name, "' collision"), &g.shape,
                       &model.warnings))
            continue;
          g.local = ToPose(c->origin);
          l.collisions.push_back(g);
        }
        int index = static_cast<int>(model.links.size());
        model.links.push_back(std::move(l));
        for (const auto& child : link->child_links) visit(child, index);
      };
  visit(urdf->getRoot(), -1);

  // The 9 driven joints: the revolute joints in chain order, then the two prismatic fingers
  // (the one that does not mimic first).
  std::vector<int> revolute, prismatic;
  for (size_t i = 0; i < model.links.size(); ++i) {
    const auto& l = model.links[i];
    if (!IsMovable(l.joint)) continue;
    (l.joint == JointKind::kRevolute ? revolute : prismatic).push_back(static_cast<int>(i));
  }
  if (revolute.size() != 7 || prismatic.size() != 2) {
    throw InputError(Msg("robot URDF '", source,
                         "': expected 7 revolute arm joints and 2 prismatic ",
                         "finger joints, found ", revolute.size(), " revolute and ",
                         prismatic.size(), " prismatic"));
  }
  auto mimics = [&](int link) {
    auto j = urdf->getJoint(model.links[link].joint_name);
    return j && j->mimic != nullptr;
  };
  if (mimics(prismatic[0]) && !mimics(prismatic[1])) std::swap(prismatic[0], prismatic[1]);
  for (int i = 0; i < 7; ++i) model.dof_links[i] = revolute[i];
  model.dof_links[7] = prismatic[0];
  model.dof_links[8] = prismatic[1];
  model.left_finger_link = prismatic[0];
  model.right_finger_link = prismatic[1];
  model.hand_link = model.FindLink("panda_hand");
  if (model.hand_link < 0) model.hand_link = model.links[prismatic[0]].parent;
  int tcp = model.FindLink("panda_hand_tcp");
  if (tcp >= 0) {
    model.tcp_link = tcp;
  } else {
    // Franka's official description has no TCP link: it is 0.1034 m along the hand's z.
    model.tcp_link = model.hand_link;
    model.tcp_offset.translation() = Eigen::Vector3d(0, 0, 0.1034);
  }
  return model;
}

}  // namespace mtp::sim
