// Scenarios of spec §5: named initial-condition distributions plus the task
// (reward, noise, termination, episode length) they are trained with.
//
// A scenario is a YAML file in envs/scenarios/<name>.yaml (embedded in the
// binary; docs/scenarios.md describes the format). ScenarioConfig is a plain
// struct: load a named scenario, then change fields in code or apply a YAML
// override map (same keys as the file, all optional) for variants such as
// `model: ffsm6-heavy-coupling`, `reward: {p_j: 0.005}`, `noise: {kind: uniform}`
// (spec §5: variants are switches, not names).
//
//   ScenarioConfig s = load_scenario("random-joints");
//   apply_scenario_overrides(s, "reward: {p_j: 0.005}\nnoise: {kind: gaussian}", "cli");
//   InitialConditions ic; ScenarioSampler sampler(s); sampler.draw(seed, ic);
#pragma once

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/noise.hpp"
#include "freefloat/envs/observation.hpp"
#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/reward.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace freefloat::common {
class Rng;
}

namespace freefloat::envs {

// Closed interval; lo == hi is a fixed value.
struct Interval {
  double lo = 0.0;
  double hi = 0.0;
  bool fixed() const { return lo == hi; }
};
using Interval3 = std::array<Interval, 3>;

// Flags that end an episode with terminated = true (default: none, as in the
// dissertation, where collisions are penalised but episodes run their 400 steps).
struct TerminationConfig {
  bool self_collision = false;
  bool base_contact = false;
  bool obstacle_collision = false;
  bool outside_cone = false;
  bool success = false;
};

// Training-only start distribution (docs/learning.md, "Starts along the way"):
// with probability `toward_target` a reset puts the arm, at rest, at
// alpha * q_reach with alpha ~ U(along), where q_reach is an inverse-kinematics
// solution for the drawn target that meets the success rule without collision
// (and alpha * q_reach is collision-free too). The drawn target is always
// kept; where no such solution is found the reset keeps the scenario's own
// start, as the other resets do. Evaluation never uses it
// (evaluation_scenario), so a run's evaluator still scores the spec §5 scenario.
struct TrainingStarts {
  double toward_target = 0.0;  // probability per reset, [0, 1]; 0 = off
  Interval along{0.0, 1.0};    // alpha's range, within [0, 1]; 1 = at the solution
  bool enabled() const { return toward_target > 0.0; }
};

// Training-only curriculum on the target orientation (docs/learning.md,
// "Orientation curriculum"): at level l in [0, 1] each drawn roll, pitch and
// yaw is lo + l * (angle - lo) of its target.rpy interval (the same random
// numbers as without it, so level 1 is the scenario's own draw). The actors'
// Collector starts at `orientation_from` and raises the level by `step`
// (at most to 1) whenever a share `gate` of the last `window` training
// episodes begun at the current level succeeded (the spec §6 rule, under
// exploration noise). Evaluation never uses it (evaluation_scenario).
struct TrainingCurriculum {
  double orientation_from = 1.0;  // starting level; 1 = off
  double step = 0.1;              // level added at each passed gate, (0, 1]
  double gate = 0.5;              // success share that passes, [0, 1]
  int window = 100;               // episodes judged per gate, >= 1
  bool enabled() const { return orientation_from < 1.0; }
};

struct ScenarioConfig {
  std::string name;                 // file stem, e.g. "random-joints"
  std::string source;               // where it was read from
  std::string model = "ffsm6";      // built-in name or path (load_model)
  bool fixed_base = false;          // weld the base (spec §5.2.1)
  std::string physics = "default";  // PhysicsOptions::preset name
  int episode_steps = 400;          // truncation limit (spec §3)

  // Joint angles at reset, rad, one interval per revolute joint; empty = home.
  std::vector<Interval> joints;
  Interval3 target_position{};
  // Target attitude = base ⊗ Rz(yaw)·Ry(pitch)·Rx(roll), angles drawn from the
  // intervals (rad) and applied in the target's own frame.
  Eigen::Quaterniond target_orientation{0.7071067811865476, 0.0, 0.7071067811865476, 0.0};
  Interval3 target_rpy{};  // roll, pitch, yaw
  bool has_obstacle = false;
  Interval3 obstacle_position{};
  double obstacle_radius = 0.1;  // m (Table 5.6)

  RewardConfig reward;
  NoiseConfig noise;
  ObservationOptions observation;  // appended learning features (observation.hpp)
  TerminationConfig terminate_on;
  TrainingStarts training_starts;          // actors only; see TrainingStarts
  TrainingCurriculum training_curriculum;  // actors only; see TrainingCurriculum
  int max_redraws = 1000;                  // a reset in collision is redrawn at most this often
};

// Loads a built-in scenario by name, or a file by path (contains '/' or ends
// in .yaml). Throws common::ConfigError naming file, key, value and range.
ScenarioConfig load_scenario(const std::string& name_or_path);
ScenarioConfig parse_scenario(const std::string& yaml_text, const std::string& source);
// Applies an override map (YAML text, same keys as a scenario file, all
// optional) on top of `scenario`; unknown keys are a ConfigError.
void apply_scenario_overrides(ScenarioConfig& scenario, const std::string& yaml_text,
                              const std::string& source);
// Turns "reward.p_j=0.005" style assignments into override YAML text.
std::string overrides_from_assignments(const std::vector<std::string>& assignments);
std::vector<std::string> builtin_scenario_names();

// Checks a (possibly hand-edited) scenario against its model: joint count,
// lo <= hi, finite values. Throws std::invalid_argument with the field name.
void validate_scenario(const ScenarioConfig& scenario, const ModelDescription& model);
// The scenario as evaluation runs it: training-only settings (training_starts,
// training_curriculum) cleared, so every evaluation starts from the spec §5 initial conditions.
ScenarioConfig evaluation_scenario(ScenarioConfig scenario);
// The model the scenario names, with the fixed-base switch applied.
ModelDescription scenario_model(const ScenarioConfig& scenario);

// One episode's initial conditions.
struct InitialConditions {
  JointVector q;
  Pose target;
  bool has_obstacle = false;
  Eigen::Vector3d obstacle = Eigen::Vector3d::Zero();
  int redraws = 0;  // draws rejected for starting in collision
};

// Draws initial conditions from a seed: the same seed gives the same draw in
// any process. Draws that start in self-collision, base contact or too close
// to the obstacle (by the scenario's reward measures) are redrawn, at most
// max_redraws times; then std::runtime_error says the scenario cannot
// produce a valid start. The training start, when on, comes after that draw
// and never changes its target. Allocation-free after construction.
class ScenarioSampler {
 public:
  ScenarioSampler(const ScenarioConfig& scenario, const ModelDescription& model);
  void draw(std::uint64_t seed, InitialConditions& out);
  // The curriculum level of the draws that follow (TrainingCurriculum), in
  // [0, 1]; starts at the scenario's training_curriculum.orientation_from.
  // Throws std::invalid_argument outside [0, 1].
  void set_curriculum_level(double level);
  double curriculum_level() const { return curriculum_level_; }

 private:
  bool in_collision(const InitialConditions& ic);
  void start_toward_target(common::Rng& rng, InitialConditions& out);
  double draw_angle(int axis, common::Rng& rng) const;  // roll, pitch, yaw at the curriculum level
  ScenarioConfig scenario_;
  ModelDescription model_;
  std::vector<double> radii_;
  ArmState scratch_;
  JointVector reach_q_;
  double curriculum_level_ = 1.0;
};

}  // namespace freefloat::envs
