#include "freefloat/envs/scenario.hpp"

#include "builtin_scenarios.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/common/units.hpp"
#include "reach_ik.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace freefloat::envs {
namespace {

using common::ConfigError;
using common::ConfigMap;
using common::Range;

Eigen::VectorXd to_vec(const Interval3& v, bool hi) {
  Eigen::VectorXd out(3);
  for (int i = 0; i < 3; ++i)
    out[i] = hi ? v[static_cast<std::size_t>(i)].hi : v[static_cast<std::size_t>(i)].lo;
  return out;
}

// Reads `key` (fixed value) or `key_lo` / `key_hi` (a range) into `value`,
// keeping the current value for whatever is absent. `scale` converts units
// (degrees in the file -> radians).
void read_triple(const ConfigMap& map, const std::string& key, Interval3& value, double scale = 1.0,
                 const std::string& suffix = "") {
  const std::string fixed = key + suffix;
  const std::string lo_key = key + "_lo" + suffix;
  const std::string hi_key = key + "_hi" + suffix;
  if (map.has(fixed)) {
    if (map.has(lo_key) || map.has(hi_key)) {
      map.fail(fixed, "give either " + fixed + " (fixed) or " + lo_key + " / " + hi_key +
                          " (a range), not both");
    }
    const Eigen::VectorXd v = map.required_vector(fixed, 3);
    for (std::size_t i = 0; i < 3; ++i)
      value[i] = {v[static_cast<Eigen::Index>(i)] * scale, v[static_cast<Eigen::Index>(i)] * scale};
    return;
  }
  const Eigen::VectorXd lo = map.vector(lo_key, 3, to_vec(value, false) / scale);
  const Eigen::VectorXd hi = map.vector(hi_key, 3, to_vec(value, true) / scale);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    if (lo[k] > hi[k]) {
      map.fail(lo_key, "element " + std::to_string(i) + " = " + std::to_string(lo[k]) +
                           " exceeds " + hi_key + " element " + std::to_string(i) + " = " +
                           std::to_string(hi[k]) + " (need lo <= hi)");
    }
    value[i] = {lo[k] * scale, hi[k] * scale};
  }
}

CollisionMeasure read_measure(const ConfigMap& map, const std::string& key,
                              CollisionMeasure current) {
  const std::string v =
      map.choice(key, current == CollisionMeasure::kCom ? "com" : "capsule", {"com", "capsule"});
  return v == "com" ? CollisionMeasure::kCom : CollisionMeasure::kCapsule;
}

void read_reward(const ConfigMap& m, RewardConfig& r) {
  const Range nonneg = Range::at_least(0.0);
  r.k_d = m.number("k_d", r.k_d, nonneg);
  r.k_theta = m.number("k_theta", r.k_theta, nonneg);
  r.k_dd = m.number("k_dd", r.k_dd, nonneg);
  r.k_dtheta = m.number("k_dtheta", r.k_dtheta, nonneg);
  r.shaping_gamma = m.number("shaping_gamma", r.shaping_gamma, {0.0, 1.0});
  r.d0 = m.number("d0", r.d0, Range::positive());
  r.theta0 =
      m.number("theta0_deg", r.theta0 / common::kRadPerDeg, {1e-9, 180.0}) * common::kRadPerDeg;
  r.r_d = m.number("r_d", r.r_d, nonneg);
  r.r_theta = m.number("r_theta", r.r_theta, nonneg);
  r.p_l = m.number("p_l", r.p_l, nonneg);
  r.d_l = m.number("d_l", r.d_l);
  r.self_measure = read_measure(m, "self_collision_measure", r.self_measure);
  r.p_base = m.number("p_base", r.p_base, nonneg);
  r.base_margin = m.number("base_margin", r.base_margin);
  r.p_ob = m.number("p_ob", r.p_ob, nonneg);
  r.d_ob = m.number("d_ob", r.d_ob);
  r.obstacle_measure = read_measure(m, "obstacle_measure", r.obstacle_measure);
  r.p_cone = m.number("p_cone", r.p_cone, nonneg);
  r.p_j = m.number("p_j", r.p_j, nonneg);
  r.success_needs_orientation = m.boolean("success_needs_orientation", r.success_needs_orientation);
  const ConfigMap cone = m.child_or_empty("cone");
  r.cone.height = cone.number("height", r.cone.height, Range::positive());
  r.cone.radius = cone.number("radius", r.cone.radius, Range::positive());
  const Eigen::VectorXd axis = cone.vector("axis", 3, r.cone.axis);
  if (axis.norm() < 1e-9) cone.fail("axis", "must be a non-zero vector (the approach axis)");
  r.cone.axis = axis.normalized();
  r.cone.activation_distance = cone.number("activation_distance", r.cone.activation_distance);
  cone.finish();
  m.finish();
}

// joints: {home: true} | {q_deg: [...]} | {lo_deg: [...], hi_deg: [...]}.
void read_joints(const ConfigMap& j, ScenarioConfig& s) {
  if (j.boolean("home", false)) {
    s.joints.clear();
  } else if (j.has("q_deg")) {
    const std::vector<double> q = j.numbers("q_deg");
    s.joints.clear();
    for (double v : q) s.joints.push_back({v * common::kRadPerDeg, v * common::kRadPerDeg});
  } else {
    const std::vector<double> lo = j.numbers("lo_deg");
    const std::vector<double> hi = j.numbers("hi_deg");
    if (lo.size() != hi.size()) {
      j.fail("hi_deg", "has " + std::to_string(hi.size()) + " entries but lo_deg has " +
                           std::to_string(lo.size()) + " (one per joint)");
    }
    if (!lo.empty()) {
      s.joints.clear();
      for (std::size_t i = 0; i < lo.size(); ++i) {
        if (lo[i] > hi[i]) {
          j.fail("lo_deg", "joint " + std::to_string(i + 1) + ": " + std::to_string(lo[i]) +
                               " > hi_deg " + std::to_string(hi[i]) + " (need lo <= hi)");
        }
        s.joints.push_back({lo[i] * common::kRadPerDeg, hi[i] * common::kRadPerDeg});
      }
    }
  }
  j.finish();
}

void read_target(const ConfigMap& t, ScenarioConfig& s) {
  read_triple(t, "position", s.target_position);
  if (t.has("orientation")) {
    const Eigen::VectorXd q = t.required_vector("orientation", 4, {-1.0, 1.0});
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      t.fail("orientation",
             "must be a unit quaternion (w, x, y, z); its norm is " + std::to_string(q.norm()));
    }
    s.target_orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized();
  }
  read_triple(t, "rpy", s.target_rpy, common::kRadPerDeg, "_deg");
  t.finish();
}

void read_obstacle(const ConfigMap& o, ScenarioConfig& s) {
  const bool gives_position = o.has("position") || o.has("position_lo") || o.has("position_hi");
  s.has_obstacle = o.boolean("enabled", s.has_obstacle || gives_position);
  read_triple(o, "position", s.obstacle_position);
  s.obstacle_radius = o.number("radius", s.obstacle_radius, Range::positive());
  o.finish();
}

void read_noise(const ConfigMap& n, ScenarioConfig& s) {
  s.noise.kind = parse_noise_kind(
      n.choice("kind", noise_kind_name(s.noise.kind), {"none", "gaussian", "uniform"}));
  s.noise.scale = n.number("scale", s.noise.scale, {0.0, 1.0});
  n.finish();
}

void read_observation(const ConfigMap& o, ScenarioConfig& s) {
  s.observation.joint_sincos = o.boolean("joint_sincos", s.observation.joint_sincos);
  s.observation.orientation_error = o.boolean("orientation_error", s.observation.orientation_error);
  o.finish();
}

void read_training_starts(const ConfigMap& t, ScenarioConfig& s) {
  s.training_starts.toward_target =
      t.number("toward_target", s.training_starts.toward_target, {0.0, 1.0});
  if (t.has("along")) {
    const Eigen::VectorXd along = t.required_vector("along", 2, {0.0, 1.0});
    if (along[0] > along[1]) t.fail("along", "needs lo <= hi (two numbers in [0, 1])");
    s.training_starts.along = {along[0], along[1]};
  }
  t.finish();
}

void read_training_curriculum(const ConfigMap& c, ScenarioConfig& s) {
  auto& k = s.training_curriculum;
  k.orientation_from = c.number("orientation_from", k.orientation_from, {0.0, 1.0});
  k.step = c.number("step", k.step, {1e-6, 1.0});
  k.gate = c.number("gate", k.gate, {0.0, 1.0});
  k.window = static_cast<int>(c.integer("window", k.window, {1, 1e6}));
  c.finish();
}

void read_termination(const ConfigMap& t, ScenarioConfig& s) {
  auto& f = s.terminate_on;
  f.self_collision = t.boolean("self_collision", f.self_collision);
  f.base_contact = t.boolean("base_contact", f.base_contact);
  f.obstacle_collision = t.boolean("obstacle_collision", f.obstacle_collision);
  f.outside_cone = t.boolean("outside_cone", f.outside_cone);
  f.success = t.boolean("success", f.success);
  t.finish();
}

// Applies every key of `map` on top of `s`; absent keys keep their values.
void read_scenario(const ConfigMap& map, ScenarioConfig& s) {
  map.string("description", "");  // free text for humans
  s.model = map.string("model", s.model);
  if (s.model.empty())
    map.fail("model", "must name a model (ffsm6, ffsm6-heavy-coupling, ffsm3) or a path");
  s.fixed_base = map.boolean("fixed_base", s.fixed_base);
  s.physics = map.choice("physics", s.physics, {"default", "fast"});
  s.episode_steps = static_cast<int>(map.integer("episode_steps", s.episode_steps, {1, 1e7}));
  s.max_redraws = static_cast<int>(map.integer("max_redraws", s.max_redraws, {0, 1e7}));
  if (map.has("joints")) read_joints(map.child("joints"), s);
  if (map.has("target")) read_target(map.child("target"), s);
  if (map.has("obstacle")) read_obstacle(map.child("obstacle"), s);
  if (map.has("reward")) read_reward(map.child("reward"), s.reward);
  if (map.has("noise")) read_noise(map.child("noise"), s);
  if (map.has("observation")) read_observation(map.child("observation"), s);
  if (map.has("training_starts")) read_training_starts(map.child("training_starts"), s);
  if (map.has("training_curriculum")) read_training_curriculum(map.child("training_curriculum"), s);
  if (map.has("terminate_on")) read_termination(map.child("terminate_on"), s);
  map.finish();
}

std::string stem_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  std::string stem = slash == std::string::npos ? path : path.substr(slash + 1);
  const auto dot = stem.rfind('.');
  if (dot != std::string::npos) stem.resize(dot);
  return stem;
}

bool looks_like_path(const std::string& s) {
  return s.find('/') != std::string::npos ||
         (s.size() > 5 && s.compare(s.size() - 5, 5, ".yaml") == 0);
}

void check_interval(const Interval& v, const std::string& field) {
  if (!std::isfinite(v.lo) || !std::isfinite(v.hi) || v.lo > v.hi) {
    throw std::invalid_argument("scenario field " + field + " = [" + std::to_string(v.lo) + ", " +
                                std::to_string(v.hi) + "]: need finite lo <= hi");
  }
}

Eigen::Quaterniond rpy_quaternion(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

double draw_in(const Interval& v, common::Rng& rng) {
  return v.fixed() ? v.lo : rng.uniform(v.lo, v.hi);
}

}  // namespace

ScenarioConfig parse_scenario(const std::string& yaml_text, const std::string& source) {
  ScenarioConfig s;
  s.source = source;
  s.name = stem_of(source);
  const ConfigMap map = ConfigMap::parse(yaml_text, source);
  if (!map.has("model"))
    map.fail("model", "required key is missing (ffsm6, ffsm6-heavy-coupling, ffsm3 or a path)");
  if (!map.has("target")) map.fail("target", "required section is missing (target position)");
  read_scenario(map, s);
  return s;
}

ScenarioConfig load_scenario(const std::string& name_or_path) {
  ScenarioConfig s;
  if (looks_like_path(name_or_path)) {
    std::string text;
    try {
      text = common::read_file(name_or_path);
    } catch (const std::exception& e) {
      throw ConfigError("cannot read scenario file: " + std::string(e.what()));
    }
    s = parse_scenario(text, name_or_path);
  } else {
    const std::string_view text = detail::builtin_scenario_text(name_or_path);
    if (text.empty()) {
      std::string names;
      for (const auto& n : builtin_scenario_names()) names += (names.empty() ? "" : ", ") + n;
      throw ConfigError("unknown scenario '" + name_or_path + "': built-in scenarios are " + names +
                        "; or give a path to a scenario .yaml file");
    }
    s = parse_scenario(std::string(text), "built-in scenario " + name_or_path);
    s.name = name_or_path;
  }
  validate_scenario(s, scenario_model(s));
  return s;
}

void apply_scenario_overrides(ScenarioConfig& scenario, const std::string& yaml_text,
                              const std::string& source) {
  if (yaml_text.find_first_not_of(" \t\r\n") == std::string::npos) return;
  read_scenario(ConfigMap::parse(yaml_text, source), scenario);
}

std::string overrides_from_assignments(const std::vector<std::string>& assignments) {
  // "a.b.c=v" -> nested flow mappings "a: {b: {c: v}}", one YAML document.
  // Keys sharing a prefix are merged by emitting block YAML per top-level key.
  struct Node {
    std::string key;
    std::string value;
    std::vector<Node> children;
  };
  Node root;
  for (const std::string& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw std::invalid_argument("override '" + a + "' must be key=value, e.g. reward.p_j=0.005");
    }
    const std::string path = a.substr(0, eq);
    const std::string value = a.substr(eq + 1);
    Node* node = &root;
    std::size_t start = 0;
    while (true) {
      const auto dot = path.find('.', start);
      const std::string part =
          path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
      if (part.empty()) throw std::invalid_argument("override '" + a + "' has an empty key part");
      Node* next = nullptr;
      for (auto& c : node->children) {
        if (c.key == part) next = &c;
      }
      if (next == nullptr) {
        node->children.push_back({part, "", {}});
        next = &node->children.back();
      }
      node = next;
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    if (!node->children.empty()) {
      throw std::invalid_argument("override '" + a + "' sets a section to a value");
    }
    node->value = value;
  }
  std::string out;
  auto emit = [&](auto& self, const Node& n, int depth) -> void {
    out += std::string(static_cast<std::size_t>(2 * depth), ' ') + n.key + ":";
    if (n.children.empty()) {
      out += " " + n.value + "\n";
      return;
    }
    out += "\n";
    for (const auto& c : n.children) self(self, c, depth + 1);
  };
  for (const auto& c : root.children) emit(emit, c, 0);
  return out;
}

std::vector<std::string> builtin_scenario_names() {
  std::vector<std::string> names;
  for (const auto n : detail::builtin_scenario_text_names()) names.emplace_back(n);
  return names;
}

ScenarioConfig evaluation_scenario(ScenarioConfig scenario) {
  scenario.training_starts = TrainingStarts{};
  scenario.training_curriculum = TrainingCurriculum{};
  return scenario;
}

ModelDescription scenario_model(const ScenarioConfig& scenario) {
  ModelDescription model = load_model(scenario.model);
  return scenario.fixed_base ? with_fixed_base(std::move(model)) : model;
}

void validate_scenario(const ScenarioConfig& s, const ModelDescription& model) {
  const std::string where = "scenario '" + s.name + "' (" + s.source + "): ";
  const int n = model.joint_count();
  if (!s.joints.empty() && static_cast<int>(s.joints.size()) != n) {
    throw std::invalid_argument(where + "joints has " + std::to_string(s.joints.size()) +
                                " entries but model '" + model.name + "' has " + std::to_string(n) +
                                " joints");
  }
  for (std::size_t i = 0; i < s.joints.size(); ++i) {
    check_interval(s.joints[i], where + "joints[" + std::to_string(i + 1) + "]");
  }
  const char* axes[] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i) {
    check_interval(s.target_position[i], where + "target.position." + axes[i]);
    check_interval(s.target_rpy[i], where + "target.rpy[" + std::to_string(i) + "]");
    if (s.has_obstacle)
      check_interval(s.obstacle_position[i], where + "obstacle.position." + axes[i]);
  }
  if (s.episode_steps < 1) throw std::invalid_argument(where + "episode_steps must be >= 1");
  if (s.max_redraws < 0) throw std::invalid_argument(where + "max_redraws must be >= 0");
  if (!(s.obstacle_radius > 0.0))
    throw std::invalid_argument(where + "obstacle.radius must be > 0");
  const RewardConfig& r = s.reward;
  const double nonneg[] = {r.k_d, r.k_theta, r.k_dd, r.k_dtheta, r.r_d, r.r_theta,
                           r.p_l, r.p_base,  r.p_ob, r.p_cone,   r.p_j};
  for (double v : nonneg) {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(where + "reward coefficients must be finite and >= 0, got " +
                                  std::to_string(v));
    }
  }
  if (!(r.shaping_gamma >= 0.0 && r.shaping_gamma <= 1.0)) {
    throw std::invalid_argument(where + "reward.shaping_gamma must be in [0, 1], got " +
                                std::to_string(r.shaping_gamma));
  }
  if (!(r.d0 > 0.0) || !(r.theta0 > 0.0)) {
    throw std::invalid_argument(where + "reward.d0 and reward.theta0_deg must be > 0");
  }
  if (!(r.cone.height > 0.0) || !(r.cone.radius > 0.0) || r.cone.axis.norm() < 1e-9) {
    throw std::invalid_argument(where +
                                "reward.cone needs height > 0, radius > 0, a non-zero axis");
  }
  if (!(s.training_starts.toward_target >= 0.0 && s.training_starts.toward_target <= 1.0)) {
    throw std::invalid_argument(where + "training_starts.toward_target must be in [0, 1], got " +
                                std::to_string(s.training_starts.toward_target));
  }
  check_interval(s.training_starts.along, where + "training_starts.along");
  if (s.training_starts.along.lo < 0.0 || s.training_starts.along.hi > 1.0) {
    throw std::invalid_argument(where + "training_starts.along must lie within [0, 1]");
  }
  const TrainingCurriculum& k = s.training_curriculum;
  if (!(k.orientation_from >= 0.0 && k.orientation_from <= 1.0) ||
      !(k.step > 0.0 && k.step <= 1.0) || !(k.gate >= 0.0 && k.gate <= 1.0) || k.window < 1) {
    throw std::invalid_argument(where +
                                "training_curriculum needs orientation_from in [0, 1], step in "
                                "(0, 1], gate in [0, 1] and window >= 1");
  }
  if (!(s.noise.scale >= 0.0 && s.noise.scale <= 1.0)) {
    throw std::invalid_argument(where + "noise.scale must be in [0, 1], got " +
                                std::to_string(s.noise.scale));
  }
  if (model.links.size() > static_cast<std::size_t>(kMaxLinks)) {
    throw std::invalid_argument(where + "model has more than kMaxLinks links");
  }
  (void)PhysicsOptions::preset(s.physics);  // throws naming the allowed presets
}

ScenarioSampler::ScenarioSampler(const ScenarioConfig& scenario, const ModelDescription& model)
    : scenario_(scenario), model_(model) {
  validate_scenario(scenario_, model_);
  for (const auto& link : model_.links) radii_.push_back(link.radius);
  if (scenario_.training_curriculum.enabled()) {
    curriculum_level_ = scenario_.training_curriculum.orientation_from;
  }
}

void ScenarioSampler::set_curriculum_level(double level) {
  if (!(level >= 0.0 && level <= 1.0)) {
    throw std::invalid_argument("scenario '" + scenario_.name +
                                "': a curriculum level must be in [0, 1], got " +
                                std::to_string(level));
  }
  curriculum_level_ = level;
}

bool ScenarioSampler::in_collision(const InitialConditions& ic) {
  Pose base;  // CoM at the origin, identity attitude (spec §1)
  forward_kinematics(model_, base, ic.q, scratch_);
  const RewardConfig& r = scenario_.reward;
  if (min_self_distance(r.self_measure, scratch_, radii_.data()) < r.d_l) return true;
  if (min_base_clearance(scratch_, radii_.data(), model_.base.size) < r.base_margin) return true;
  if (ic.has_obstacle && min_obstacle_distance(r.obstacle_measure, scratch_, radii_.data(),
                                               ic.obstacle, scenario_.obstacle_radius) < r.d_ob) {
    return true;
  }
  return false;
}

void ScenarioSampler::start_toward_target(common::Rng& rng, InitialConditions& out) {
  // A start counts only if the IK pose at alpha = 1 meets the success rule
  // (d < d0, and ϑ < ϑ0 where success needs it) and is collision-free, and
  // the start pose alpha * q itself is collision-free. The solver tries home,
  // then random starts near home (every joint in [-pi/2, pi/2]). When none
  // qualifies, the scenario's own start (already in out.q, collision-free)
  // stays. The target is never redrawn for a training start.
  constexpr int kRandomIkStarts = 8;
  const double alpha = draw_in(scenario_.training_starts.along, rng);
  detail::ReachSolver solver(model_, scenario_.reward, scenario_.obstacle_radius);
  detail::ReachTask task;
  task.target = out.target;
  task.has_obstacle = out.has_obstacle;
  task.obstacle = out.obstacle;
  const int n = model_.joint_count();
  JointVector start = JointVector::Zero(n);
  detail::ReachCandidate solution;
  for (int attempt = 0; attempt <= kRandomIkStarts; ++attempt) {
    if (attempt > 0) {
      for (int j = 0; j < n; ++j) start[j] = rng.uniform(-0.5, 0.5) * std::numbers::pi;
    }
    solver.descend(task, start, solution);
    if (!solution.success || !solution.collision_free) continue;
    reach_q_ = alpha * solution.q;
    if (!solver.collision_free(task, reach_q_)) continue;
    out.q = reach_q_;
    return;
  }
}

double ScenarioSampler::draw_angle(int axis, common::Rng& rng) const {
  const Interval& range = scenario_.target_rpy[static_cast<std::size_t>(axis)];
  const double angle = draw_in(range, rng);
  // Level 1 returns the draw itself (bit for bit the scenario without a curriculum).
  return curriculum_level_ >= 1.0 ? angle : range.lo + curriculum_level_ * (angle - range.lo);
}

void ScenarioSampler::draw(std::uint64_t seed, InitialConditions& out) {
  common::Rng rng(seed);
  const int n = model_.joint_count();
  out.redraws = 0;
  // The scenario's own draw, redrawn while its start is in collision (§6.1).
  // It does not depend on training_starts, so the targets (and obstacles) of
  // a seed are the same with training starts on or off.
  for (;;) {
    out.q.setZero(n);
    for (std::size_t i = 0; i < scenario_.joints.size(); ++i) {
      out.q[static_cast<Eigen::Index>(i)] = draw_in(scenario_.joints[i], rng);
    }
    for (int i = 0; i < 3; ++i) {
      out.target.position[i] = draw_in(scenario_.target_position[static_cast<std::size_t>(i)], rng);
    }
    const double roll = draw_angle(0, rng);
    const double pitch = draw_angle(1, rng);
    const double yaw = draw_angle(2, rng);
    out.target.orientation =
        (scenario_.target_orientation * rpy_quaternion(roll, pitch, yaw)).normalized();
    out.has_obstacle = scenario_.has_obstacle;
    if (out.has_obstacle) {
      for (int i = 0; i < 3; ++i) {
        out.obstacle[i] = draw_in(scenario_.obstacle_position[static_cast<std::size_t>(i)], rng);
      }
    } else {
      out.obstacle.setZero();
    }
    if (!in_collision(out)) break;
    if (out.redraws >= scenario_.max_redraws) {
      throw std::runtime_error(
          "scenario '" + scenario_.name + "': " + std::to_string(out.redraws + 1) +
          " consecutive initial draws started in collision (self-collision below d_l, link-base "
          "contact, or a link within d_ob of the obstacle); widen the joint/obstacle ranges, lower "
          "reward.d_l / reward.d_ob, or raise max_redraws");
    }
    ++out.redraws;
  }
  // Drawn after the scenario's draw, and only when on, so that draw is unchanged.
  if (scenario_.training_starts.enabled() &&
      rng.uniform() < scenario_.training_starts.toward_target) {
    start_toward_target(rng, out);
  }
}

}  // namespace freefloat::envs
