#include "freefloat/envs/model.hpp"

#include "builtin_models.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/common/number_text.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace freefloat::envs {

using common::ConfigError;
using common::ConfigMap;
using common::Range;

int ModelDescription::joint_count() const {
  return static_cast<int>(std::count_if(links.begin(), links.end(), [](const LinkDescription& l) {
    return l.joint_type == JointType::kRevolute;
  }));
}

JointVector ModelDescription::torque_limits() const {
  JointVector out(joint_count());
  int j = 0;
  for (const auto& l : links) {
    if (l.joint_type == JointType::kRevolute) out[j++] = l.torque_limit;
  }
  return out;
}

double ModelDescription::arm_mass() const {
  double m = 0.0;
  for (const auto& l : links) m += l.mass;
  return m;
}

Eigen::Vector3d ModelDescription::home_ee_position() const {
  double z = mount_point().z();
  for (const auto& l : links) z += l.length;
  return {0.0, 0.0, z};
}

namespace {

// A principal inertia triple of a real rigid body satisfies the triangle
// inequality (each moment at most the sum of the other two); the small
// relative slack admits thin rods given to a few digits.
void check_inertia(const ConfigMap& map, const Eigen::Vector3d& inertia) {
  for (int a = 0; a < 3; ++a) {
    const double others = inertia[(a + 1) % 3] + inertia[(a + 2) % 3];
    if (inertia[a] > others * (1.0 + 1e-9)) {
      // (ostringstream rather than string '+': GCC 12 warns falsely on the latter.)
      std::ostringstream msg;
      msg.precision(6);
      msg << "[" << inertia[0] << ", " << inertia[1] << ", " << inertia[2]
          << "] is not a physical inertia: element " << a << " = " << inertia[a]
          << " exceeds the sum of the other two (" << others
          << "); allowed: each moment <= sum of the other two";
      map.fail("inertia", msg.str());
    }
  }
}

BaseDescription parse_base(const ConfigMap& map) {
  BaseDescription base;
  base.mass = map.required_number("mass", Range::positive());
  base.size = map.required_number("size", Range::positive());
  base.inertia = map.required_vector("inertia", 3, Range::positive());
  check_inertia(map, base.inertia);
  base.fixed = map.boolean("fixed", false);
  map.finish();
  return base;
}

LinkDescription parse_link(const ConfigMap& map, int index) {
  LinkDescription link;
  link.name = map.string("name", "link" + std::to_string(index + 1));
  link.mass = map.required_number("mass", Range::positive());
  link.length = map.required_number("length", Range::positive());
  link.inertia = map.required_vector("inertia", 3, Range::positive());
  check_inertia(map, link.inertia);
  link.radius = map.number("radius", 0.05, Range::positive());
  const std::string joint = map.choice("joint", "revolute", {"revolute", "fixed"});
  if (joint == "fixed") {
    link.joint_type = JointType::kFixed;
    // Explicitly refused rather than ignored: a user who writes an axis or a
    // limit on a fixed joint most likely meant a revolute one.
    if (map.has("axis"))
      map.fail("axis",
               "not allowed on a fixed joint (joint: fixed); remove it or use joint: revolute");
    if (map.has("torque_limit")) {
      map.fail("torque_limit",
               "not allowed on a fixed joint (joint: fixed); remove it or use joint: revolute");
    }
    map.vector("axis", 3, Eigen::Vector3d::UnitZ());
    map.number("torque_limit", 0.0);
    link.torque_limit = 0.0;
  } else {
    link.joint_type = JointType::kRevolute;
    const Eigen::Vector3d axis = map.required_vector("axis", 3);
    const double norm = axis.norm();
    if (!(norm > 1e-9)) {
      map.fail("axis",
               "[" + common::short_number(axis[0]) + ", " + common::short_number(axis[1]) + ", " +
                   common::short_number(axis[2]) +
                   "] cannot be normalised; allowed: any non-zero vector (it is normalised)");
    }
    link.joint_axis = axis / norm;
    link.torque_limit = map.required_number("torque_limit", Range::positive());
  }
  map.finish();
  return link;
}

}  // namespace

ModelDescription parse_model(const std::string& yaml_text, const std::string& source) {
  const ConfigMap map = ConfigMap::parse(yaml_text, source);
  ModelDescription model;
  model.source = source;
  model.name = map.required_string("name");
  if (model.name.empty()) map.fail("name", "must not be empty");
  model.base = parse_base(map.child("base"));
  model.default_substeps = static_cast<int>(map.integer("default_substeps", 0, {0, 100000}));
  model.substep_rotation = map.number("substep_rotation", 0.0, {0.0, 0.5});
  if (model.substep_rotation > 0.0 && model.substep_rotation < 0.01) {
    map.fail("substep_rotation", "must be 0 (the presets' own) or in [0.01, 0.5] rad");
  }
  const std::vector<ConfigMap> links = map.list("links");
  if (links.empty()) map.fail("links", "needs at least one link");
  if (static_cast<int>(links.size()) > kMaxLinks) {
    map.fail("links", std::to_string(links.size()) + " links; allowed: at most " +
                          std::to_string(kMaxLinks) + " (kMaxLinks)");
  }
  for (std::size_t i = 0; i < links.size(); ++i) {
    model.links.push_back(parse_link(links[i], static_cast<int>(i)));
  }
  const int joints = model.joint_count();
  if (joints == 0)
    map.fail("links", "has no revolute joint; allowed: 1 to " + std::to_string(kMaxJoints));
  if (joints > kMaxJoints) {
    map.fail("links", std::to_string(joints) + " revolute joints; allowed: at most " +
                          std::to_string(kMaxJoints) + " (kMaxJoints)");
  }
  map.finish();
  return model;
}

std::vector<std::string> builtin_model_names() {
  std::vector<std::string> names;
  for (const auto n : detail::builtin_model_text_names()) names.emplace_back(n);
  std::sort(names.begin(), names.end());
  return names;
}

ModelDescription load_model(const std::string& name_or_path) {
  const bool is_path =
      name_or_path.find('/') != std::string::npos ||
      (name_or_path.size() >= 5 && name_or_path.compare(name_or_path.size() - 5, 5, ".yaml") == 0);
  if (is_path) {
    std::ifstream in(name_or_path, std::ios::binary);
    if (!in) {
      throw ConfigError(name_or_path +
                        ": cannot open model description (does it exist and is it readable?)");
    }
    std::ostringstream text;
    text << in.rdbuf();
    return parse_model(text.str(), name_or_path);
  }
  const std::string_view text = detail::builtin_model_text(name_or_path);
  if (text.empty()) {
    std::string known;
    for (const auto& n : builtin_model_names()) known += (known.empty() ? "" : ", ") + n;
    throw ConfigError("unknown model '" + name_or_path + "'; built-in models: " + known +
                      " (or give the path of a description file, see docs/physics.md)");
  }
  return parse_model(std::string(text), "built-in model " + name_or_path);
}

ModelDescription with_fixed_base(ModelDescription model) {
  model.base.fixed = true;
  return model;
}

}  // namespace freefloat::envs
