#include "chain.hpp"

#include <stdexcept>
#include <string>

namespace freefloat::envs::detail {

Chain build_chain(const ModelDescription& model) {
  Chain c;
  const int n = static_cast<int>(model.links.size());
  c.part_count = n + 1;
  c.mount = model.mount_point();

  // Home positions of the part frames (base centre at the origin, spec §1).
  std::array<Eigen::Vector3d, kMaxParts> home{};
  std::array<double, kMaxParts> mass{};
  std::array<Eigen::Vector3d, kMaxParts> inertia{};
  home[0] = Eigen::Vector3d::Zero();
  mass[0] = model.base.mass;
  inertia[0] = model.base.inertia;
  c.group_of_part[0] = 0;
  c.joint_of_part[0] = -1;
  c.root_part_of_group[0] = 0;
  c.half_length[0] = 0.0;
  c.axis[0] = Eigen::Vector3d::UnitZ();
  c.group_count = 1;
  double z = c.mount.z();
  for (int k = 1; k <= n; ++k) {
    const LinkDescription& link = model.links[k - 1];
    c.half_length[k] = 0.5 * link.length;
    home[k] = Eigen::Vector3d(0.0, 0.0, z + 0.5 * link.length);
    z += link.length;
    mass[k] = link.mass;
    inertia[k] = link.inertia;
    c.axis[k] = link.joint_axis;
    if (link.joint_type == JointType::kRevolute) {
      c.joint_of_part[k] = c.joint_count;
      c.part_of_joint[c.joint_count] = k;
      ++c.joint_count;
      c.group_of_part[k] = c.group_count;
      c.root_part_of_group[c.group_count] = k;
      ++c.group_count;
    } else {
      c.joint_of_part[k] = -1;
      c.group_of_part[k] = c.group_of_part[k - 1];
    }
  }

  // Mass properties of each group about its CoM (parallel-axis theorem).
  for (int g = 0; g < c.group_count; ++g) {
    double m = 0.0;
    Eigen::Vector3d com = Eigen::Vector3d::Zero();
    for (int k = 0; k < c.part_count; ++k) {
      if (c.group_of_part[k] != g) continue;
      m += mass[k];
      com += mass[k] * home[k];
    }
    com /= m;
    Eigen::Matrix3d inertia_sum = Eigen::Matrix3d::Zero();
    for (int k = 0; k < c.part_count; ++k) {
      if (c.group_of_part[k] != g) continue;
      const Eigen::Vector3d d = home[k] - com;
      c.offset[k] = d;
      inertia_sum += inertia[k].asDiagonal();
      inertia_sum += mass[k] * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
    }
    c.group_mass[g] = m;
    c.group_inertia[g] = inertia_sum;
  }
  return c;
}

void part_poses(const Chain& chain, const Eigen::Matrix3d& base_rotation,
                const Eigen::Vector3d& base_position, const JointVector& q, PartPoses& out) {
  out.rotation[0] = base_rotation;
  out.position[0] = base_position;
  Eigen::Vector3d joint_point = base_position + base_rotation * chain.mount;
  for (int k = 1; k < chain.part_count; ++k) {
    const int j = chain.joint_of_part[k];
    if (j >= 0) {
      out.rotation[k] =
          out.rotation[k - 1] * Eigen::AngleAxisd(q[j], chain.axis[k]).toRotationMatrix();
    } else {
      out.rotation[k] = out.rotation[k - 1];
    }
    const Eigen::Vector3d along = out.rotation[k].col(2) * chain.half_length[k];
    out.position[k] = joint_point + along;
    joint_point = out.position[k] + along;
  }
}

void write_kinematics(const Chain& chain, const PartPoses& poses, const JointVector& q,
                      ArmState& out) {
  out.base.position = poses.position[0];
  out.base.orientation = Eigen::Quaterniond(poses.rotation[0]);
  out.q = q;
  const int links = chain.part_count - 1;
  out.link_count = links;
  out.link_com.resize(3, links);
  out.link_proximal.resize(3, links);
  out.link_distal.resize(3, links);
  for (int k = 1; k < chain.part_count; ++k) {
    const Eigen::Vector3d along = poses.rotation[k].col(2) * chain.half_length[k];
    out.link_com.col(k - 1) = poses.position[k];
    out.link_proximal.col(k - 1) = poses.position[k] - along;
    out.link_distal.col(k - 1) = poses.position[k] + along;
  }
  const int last = chain.part_count - 1;
  out.ee.position = out.link_distal.col(last - 1);
  out.ee.orientation = Eigen::Quaterniond(poses.rotation[last]);
  // One sign for the double cover (spec §1): w >= 0.
  if (out.ee.orientation.w() < 0.0) out.ee.orientation.coeffs() *= -1.0;
  if (out.base.orientation.w() < 0.0) out.base.orientation.coeffs() *= -1.0;
}

}  // namespace freefloat::envs::detail

namespace freefloat::envs {

void forward_kinematics(const ModelDescription& model, const Pose& base, const JointVector& q,
                        ArmState& out) {
  const detail::Chain chain = detail::build_chain(model);
  if (q.size() != chain.joint_count) {
    throw std::invalid_argument("forward_kinematics: " + std::to_string(q.size()) +
                                " joint angles given, model '" + model.name + "' has " +
                                std::to_string(chain.joint_count) + " revolute joints");
  }
  detail::PartPoses poses;
  detail::part_poses(chain, base.orientation.normalized().toRotationMatrix(), base.position, q,
                     poses);
  out = ArmState{};
  detail::write_kinematics(chain, poses, q, out);
  out.dq = JointVector::Zero(chain.joint_count);
}

}  // namespace freefloat::envs
