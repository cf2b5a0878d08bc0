// Manipulator descriptions: the immutable model (in the manner of mjModel).
//
// A model is data: a YAML description (format in docs/physics.md) read into
// ModelDescription and never changed afterwards. The built-in models of spec
// §2 (`ffsm6`, `ffsm6-heavy-coupling`, `ffsm3`) ship as files in envs/models/
// and are embedded in the binary; a user adds an arm by writing a new file
// and passing its path wherever a model name is accepted.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

namespace freefloat::envs {

// Upper bounds that let hot-path state use fixed-capacity Eigen types
// (no heap allocation per step). A description exceeding them is refused.
inline constexpr int kMaxJoints = 12;
inline constexpr int kMaxLinks = 16;

using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;

enum class JointType { kRevolute, kFixed };

struct LinkDescription {
  std::string name;
  double mass = 0.0;    // kg
  double length = 0.0;  // m, along the link's local z axis
  Eigen::Vector3d inertia =
      Eigen::Vector3d::Zero();  // diag (Ixx, Iyy, Izz) about the CoM, link frame
  double radius = 0.05;         // m, capsule radius for capsule collision checks
  // The joint at the link's proximal end (spec §2: joint i sits at the distal
  // end of link i-1, joint 1 at the mount point on the base's top face).
  JointType joint_type = JointType::kRevolute;
  Eigen::Vector3d joint_axis = Eigen::Vector3d::UnitZ();  // unit, inertial frame at home
  double torque_limit = 0.0;                              // N·m, |u| <= limit; 0 for fixed joints
};

struct BaseDescription {
  double mass = 0.0;                                  // kg
  double size = 0.0;                                  // m, cube edge
  Eigen::Vector3d inertia = Eigen::Vector3d::Zero();  // diag about the CoM
  bool fixed = false;                                 // welded to the world (spec §5.2.1)
};

struct ModelDescription {
  std::string name;
  std::string source;  // where it was read from, for messages and snapshots
  BaseDescription base;
  std::vector<LinkDescription> links;  // proximal to distal; the EE is the distal end of the last
  // Substeps of the "default" physics preset for this model; 0 = the preset's
  // own (8). For arms that need more to meet the accuracy target (ffsm3: 12,
  // docs/physics.md). The "fast" preset is not affected.
  int default_substeps = 0;
  // Rotation per substep at which the presets' adaptive split engages, rad:
  // "default" uses it, "fast" twice it; 0 = the presets' own (0.05 / 0.1).
  // An arm without a light off-axis link may take larger steps (the
  // roll-wrist variants: 0.25, docs/physics.md "Runaway rates").
  double substep_rotation = 0.0;

  int joint_count() const;            // number of revolute (actuated) joints
  JointVector torque_limits() const;  // of the revolute joints, in order
  double arm_mass() const;
  Eigen::Vector3d mount_point() const { return {0.0, 0.0, 0.5 * base.size}; }
  Eigen::Vector3d home_ee_position() const;
};

// Loads a built-in model by name or a description file by path (anything
// containing '/' or ending in .yaml). Throws common::ConfigError with the
// file, key and allowed range on an invalid description.
ModelDescription load_model(const std::string& name_or_path);
ModelDescription parse_model(const std::string& yaml_text, const std::string& source);
std::vector<std::string> builtin_model_names();

// Returns a copy with the base welded to the world (spec §5.2.1).
ModelDescription with_fixed_base(ModelDescription model);

}  // namespace freefloat::envs
