#include "sim/kinematics.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "common/error.h"

namespace mtp::sim {

namespace {

Pose FromKdl(const KDL::Frame& f) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = f.M(i, j);
  Pose p;
  p.p = Eigen::Vector3d(f.p.x(), f.p.y(), f.p.z());
  p.q = Eigen::Quaterniond(r).normalized();
  return p;
}

// One chain from the root to a link, and which of our 9 dofs drive its joints.
struct LinkChain {
  KDL::Chain chain;
  std::vector<int> dof_of_joint;  // per KDL joint (non-fixed), our dof index
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
  mutable KDL::JntArray q;
};

}  // namespace

struct Kinematics::Impl {
  std::vector<LinkChain> links;  // per RobotModel link
  KDL::Chain tcp_chain;          // root -> TCP (arm joints only)
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> tcp_fk;
  std::unique_ptr<KDL::ChainJntToJacSolver> tcp_jac;
  mutable KDL::JntArray q7{7};
  mutable KDL::Jacobian jac{7};
};

Kinematics::Kinematics(const RobotModel& model) : impl_(std::make_unique<Impl>()) {
  KDL::Tree tree;
  if (!kdl_parser::treeFromString(model.xml, tree))
    throw InputError(Msg("robot URDF '", model.source, "': kdl_parser could not build a tree"));
  const std::string root = model.links[0].name;
  std::vector<std::string> dof_joint(9);
  for (int i = 0; i < 9; ++i) dof_joint[i] = model.links[model.dof_links[i]].joint_name;
  for (int i = 0; i < 7; ++i) {
    lower_[i] = model.links[model.dof_links[i]].lower;
    upper_[i] = model.links[model.dof_links[i]].upper;
  }

  impl_->links.resize(model.links.size());
  for (size_t li = 0; li < model.links.size(); ++li) {
    LinkChain& lc = impl_->links[li];
    if (li == 0) {
      lc.chain = KDL::Chain();
    } else if (!tree.getChain(root, model.links[li].name, lc.chain)) {
      throw InputError(Msg("robot URDF '", model.source, "': KDL has no chain to link '",
                           model.links[li].name, "'"));
    }
    for (unsigned s = 0; s < lc.chain.getNrOfSegments(); ++s) {
      const KDL::Joint& j = lc.chain.getSegment(s).getJoint();
      if (j.getType() == KDL::Joint::None) continue;
      int dof = -1;
      for (int d = 0; d < 9; ++d)
        if (dof_joint[d] == j.getName()) dof = d;
      MTP_CHECK(dof >= 0, "KDL joint ", j.getName(), " is not one of the 9 driven joints");
      lc.dof_of_joint.push_back(dof);
    }
    lc.fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(lc.chain);
    lc.q = KDL::JntArray(lc.chain.getNrOfJoints());
  }
  if (!tree.getChain(root, model.links[model.tcp_link].name, impl_->tcp_chain))
    throw InputError(Msg("robot URDF '", model.source, "': KDL has no chain to the TCP link"));
  if (!model.tcp_offset.isApprox(Eigen::Isometry3d::Identity())) {
    const Eigen::Vector3d t = model.tcp_offset.translation();
    impl_->tcp_chain.addSegment(KDL::Segment("tcp", KDL::Joint(KDL::Joint::None),
                                             KDL::Frame(KDL::Vector(t.x(), t.y(), t.z()))));
  }
  if (impl_->tcp_chain.getNrOfJoints() != 7)
    throw InputError(Msg("robot URDF '", model.source, "': the chain to the TCP has ",
                         impl_->tcp_chain.getNrOfJoints(), " joints, expected 7"));
  impl_->tcp_fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(impl_->tcp_chain);
  impl_->tcp_jac = std::make_unique<KDL::ChainJntToJacSolver>(impl_->tcp_chain);
}

Kinematics::~Kinematics() = default;

int Kinematics::num_links() const { return static_cast<int>(impl_->links.size()); }

Pose Kinematics::LinkPose(const Eigen::VectorXd& q, int link_index) const {
  MTP_CHECK(link_index >= 0 && link_index < num_links(), "link index ", link_index);
  MTP_CHECK(q.size() == 9, "LinkPose needs 9 joint values, got ", q.size());
  const LinkChain& lc = impl_->links[link_index];
  for (size_t j = 0; j < lc.dof_of_joint.size(); ++j) lc.q(j) = q[lc.dof_of_joint[j]];
  KDL::Frame f;
  lc.fk->JntToCart(lc.q, f);
  return FromKdl(f);
}

Pose Kinematics::TcpPose(const Eigen::VectorXd& q) const {
  MTP_CHECK(q.size() >= 7, "TcpPose needs 7 arm values, got ", q.size());
  for (int i = 0; i < 7; ++i) impl_->q7(i) = q[i];
  KDL::Frame f;
  impl_->tcp_fk->JntToCart(impl_->q7, f);
  return FromKdl(f);
}

Eigen::Matrix<double, 6, 7> Kinematics::TcpJacobian(const Eigen::VectorXd& q) const {
  MTP_CHECK(q.size() >= 7, "TcpJacobian needs 7 arm values, got ", q.size());
  for (int i = 0; i < 7; ++i) impl_->q7(i) = q[i];
  impl_->tcp_jac->JntToJac(impl_->q7, impl_->jac);
  return impl_->jac.data;
}

bool Kinematics::SolveIk(const Pose& target, const Eigen::VectorXd& q_init, Eigen::VectorXd* q_out,
                         const IkOptions& options, int* iterations) const {
  MTP_CHECK(q_init.size() >= 7, "SolveIk needs 7 arm values");
  Eigen::Matrix<double, 7, 1> q = q_init.head<7>();
  const Eigen::Matrix3d r_target = target.q.normalized().toRotationMatrix();
  bool converged = false;
  int it = 0;
  for (;; ++it) {
    Pose cur = TcpPose(q);
    Eigen::Matrix<double, 6, 1> err;
    err.head<3>() = target.p - cur.p;
    Eigen::AngleAxisd aa(r_target * cur.q.toRotationMatrix().transpose());
    err.tail<3>() = aa.axis() * aa.angle();
    if (err.head<3>().norm() < options.position_tolerance &&
        err.tail<3>().norm() < options.rotation_tolerance) {
      converged = true;
      break;
    }
    if (it >= options.max_iterations) break;
    Eigen::Matrix<double, 6, 7> j = TcpJacobian(q);
    Eigen::Matrix<double, 6, 6> jjt = j * j.transpose();
    jjt.diagonal().array() += options.damping * options.damping;
    Eigen::Matrix<double, 7, 1> dq = j.transpose() * jjt.ldlt().solve(err);
    const double n = dq.cwiseAbs().maxCoeff();
    if (n > options.max_step) dq *= options.max_step / n;
    q = (q + dq).cwiseMax(lower_).cwiseMin(upper_);
  }
  if (iterations) *iterations = it;
  *q_out = q;
  return converged;
}

}  // namespace mtp::sim
