#include "freefloat/envs/env.hpp"

#include "angles.hpp"
#include "freefloat/common/random.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::envs {
namespace {

// Streams of one episode seed: the initial draw and the observation noise are
// independent, so switching noise on does not change the episode's start.
constexpr std::uint64_t kDrawStream = 0;
constexpr std::uint64_t kNoiseStream = 1;

}  // namespace

struct Env::Impl {
  ScenarioConfig scenario;
  ModelDescription model;
  Physics physics;
  ObservationLayout layout;
  ScenarioSampler sampler;
  std::vector<double> radii;
  JointVector torque_limits;
  JointVector torques;
  InitialState initial;
  InitialConditions ic;
  TaskGeometry geometry;
  ArmState arm;
  common::Rng noise_rng;
  StepInfo episode;  // running statistics of the current episode
  double previous_d = -1.0;
  double previous_theta = -1.0;
  bool active = false;

  Impl(const ScenarioConfig& s, ModelDescription m)
      : scenario(s),
        model(std::move(m)),
        physics(model, PhysicsOptions::preset(s.physics, model)),
        layout(make_observation_layout(model.joint_count(), s.has_obstacle, s.observation)),
        sampler(s, model),
        torque_limits(model.torque_limits()) {
    for (const auto& link : model.links) radii.push_back(link.radius);
    torques.setZero(model.joint_count());
    geometry.has_obstacle = s.has_obstacle;
    geometry.obstacle_radius = s.obstacle_radius;
    geometry.base_size = model.base.size;
  }

  void write_observation(Eigen::Ref<Eigen::VectorXf> obs) {
    const auto noisy = [&](double v) { return v * noise_factor(scenario.noise, noise_rng); };
    const int n = static_cast<int>(arm.q.size());
    int k = 0;
    const auto put = [&](double v) { obs[k++] = static_cast<float>(v); };
    // With the sin/cos features on, the angle itself is given in (-pi, pi]:
    // the unwrapped angle of a spinning joint grows without bound.
    const bool wrap_q = scenario.observation.joint_sincos;
    for (int i = 0; i < n; ++i) put(wrap_q ? detail::wrap_angle(arm.q[i]) : arm.q[i]);
    for (int i = 0; i < n; ++i) put(arm.dq[i]);
    for (int i = 0; i < 3; ++i) put(arm.ee.position[i]);
    // q and -q are one rotation. The EE's sign is taken in the target's
    // hemisphere, so the observed EE quaternion is continuous everywhere
    // except 180 degrees away from the target, the pose farthest from
    // success (a w >= 0 rule would jump at 180 degrees from home instead,
    // wherever the target is).
    const Eigen::Quaterniond target_q = detail::sign_fixed(geometry.target.orientation);
    Eigen::Quaterniond ee_q = arm.ee.orientation.normalized();
    if (ee_q.dot(target_q) < 0.0) ee_q.coeffs() = -ee_q.coeffs();
    put(ee_q.w());
    put(ee_q.x());
    put(ee_q.y());
    put(ee_q.z());
    for (int i = 0; i < 3; ++i) put(arm.ee_twist.linear[i]);
    for (int i = 0; i < 3; ++i) put(arm.ee_twist.angular[i]);
    Eigen::Vector3d target_p;
    for (int i = 0; i < 3; ++i) target_p[i] = noisy(geometry.target.position[i]);
    for (int i = 0; i < 3; ++i) put(target_p[i]);
    // Each component noised as eq. 5.5 says, then renormalised so the
    // observation stays a rotation.
    const Eigen::Quaterniond& tq = target_q;
    Eigen::Quaterniond nq(noisy(tq.w()), noisy(tq.x()), noisy(tq.y()), noisy(tq.z()));
    nq = detail::sign_fixed(nq.norm() > 1e-12 ? nq.normalized() : tq);
    put(nq.w());
    put(nq.x());
    put(nq.y());
    put(nq.z());
    // The targets of spec §5 are at rest; the slots exist for moving targets
    // (§7.4 tumbling) and are noised like the rest of the target state.
    for (int i = 0; i < 6; ++i) put(noisy(0.0));
    if (geometry.has_obstacle) {
      for (int i = 0; i < 3; ++i) put(noisy(geometry.obstacle[i]));
    }
    for (int i = 0; i < 3; ++i) put(target_p[i] - arm.ee.position[i]);
    put(noisy(episode.terms.d));
    put(noisy(episode.terms.theta));
    if (scenario.observation.joint_sincos) {
      for (int i = 0; i < n; ++i) put(std::sin(arm.q[i]));
      for (int i = 0; i < n; ++i) put(std::cos(arm.q[i]));
    }
    if (scenario.observation.orientation_error) {
      // From the (noisy) observed target attitude, like ϑ's other inputs.
      const Eigen::Vector3d v = orientation_error_vector(nq, ee_q);
      for (int i = 0; i < 3; ++i) put(v[i]);
    }
  }

  void check_obs(const Eigen::Ref<Eigen::VectorXf>& obs) const {
    if (obs.size() != layout.size()) {
      throw std::invalid_argument("observation buffer has " + std::to_string(obs.size()) +
                                  " entries; scenario '" + scenario.name + "' needs " +
                                  std::to_string(layout.size()));
    }
  }

  void update_terms(StepInfo& info) {
    evaluate_reward(scenario.reward, geometry, arm, radii.data(), previous_d, previous_theta,
                    info.terms);
    previous_d = info.terms.d;
    previous_theta = info.terms.theta;
  }
};

Env::Env(const ScenarioConfig& scenario) {
  ModelDescription model = scenario_model(scenario);
  validate_scenario(scenario, model);
  impl_ = std::make_unique<Impl>(scenario, std::move(model));
}

Env::~Env() = default;
Env::Env(Env&&) noexcept = default;
Env& Env::operator=(Env&&) noexcept = default;

int Env::observation_size() const { return impl_->layout.size(); }
int Env::action_size() const { return impl_->model.joint_count(); }
const ObservationLayout& Env::observation_layout() const { return impl_->layout; }
const ScenarioConfig& Env::scenario() const { return impl_->scenario; }
const ModelDescription& Env::model() const { return impl_->model; }
const ArmState& Env::arm_state() const { return impl_->arm; }
const InitialConditions& Env::initial_conditions() const { return impl_->ic; }
int Env::physics_substeps() const { return impl_->physics.options().substeps; }
const std::string& Env::divergence_message() const { return impl_->physics.divergence_message(); }
void Env::set_curriculum_level(double level) { impl_->sampler.set_curriculum_level(level); }
double Env::curriculum_level() const { return impl_->sampler.curriculum_level(); }

void Env::reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXf> obs, StepInfo& info) {
  Impl& m = *impl_;
  m.check_obs(obs);
  m.sampler.draw(common::derive_seed(seed, kDrawStream), m.ic);
  m.noise_rng.seed(common::derive_seed(seed, kNoiseStream));
  m.geometry.target = m.ic.target;
  m.geometry.obstacle = m.ic.obstacle;
  m.initial.q = m.ic.q;
  m.initial.dq.setZero(m.ic.q.size());
  m.initial.base_twist = Twist{};
  m.physics.reset(m.initial);
  m.physics.read_state(m.arm);
  m.previous_d = -1.0;
  m.previous_theta = -1.0;

  StepInfo& e = m.episode;
  e = StepInfo{};
  e.episode_seed = seed;
  e.reset_redraws = m.ic.redraws;
  m.update_terms(e);
  e.min_d = e.terms.d;
  e.min_theta = e.terms.theta;
  // The reset reward is not part of any transition; report 0.
  e.reward = 0.0;
  m.active = true;
  info = e;
  m.write_observation(obs);
}

void Env::step(const Eigen::Ref<const Eigen::VectorXf>& action, Eigen::Ref<Eigen::VectorXf> obs,
               StepInfo& info) {
  Impl& m = *impl_;
  if (!m.active) {
    throw std::logic_error("Env::step() of scenario '" + m.scenario.name +
                           "' called before reset() or after the episode ended; call reset()");
  }
  m.check_obs(obs);
  const int n = action_size();
  if (action.size() != n) {
    throw std::invalid_argument("action has " + std::to_string(action.size()) +
                                " entries; model '" + m.model.name + "' has " + std::to_string(n) +
                                " joints");
  }
  int clamped = 0;
  for (int i = 0; i < n; ++i) {
    const float a = action[i];
    if (std::isnan(a)) {
      throw std::invalid_argument("action[" + std::to_string(i) +
                                  "] is NaN; actions must be numbers in [-1, 1]");
    }
    const double c = std::clamp(static_cast<double>(a), -1.0, 1.0);
    if (c != static_cast<double>(a)) ++clamped;
    m.torques[i] = c * m.torque_limits[i];
  }
  m.physics.step(m.torques);
  m.physics.read_state(m.arm);

  StepInfo& e = m.episode;
  m.update_terms(e);
  ++e.step;
  e.clamped_actions = clamped;
  e.diverged = m.physics.diverged();
  e.physics_substeps = m.physics.last_substeps();
  e.reward = e.terms.total;
  e.min_d = std::min(e.min_d, e.terms.d);
  e.min_theta = std::min(e.min_theta, e.terms.theta);
  e.obstacle_contact_in_episode = e.obstacle_contact_in_episode || e.terms.obstacle_flag;
  e.self_collision_in_episode = e.self_collision_in_episode || e.terms.self_collision_flag;
  e.success_and_avoid = e.terms.success && !e.obstacle_contact_in_episode;
  const TerminationConfig& t = m.scenario.terminate_on;
  e.terminated = (t.self_collision && e.terms.self_collision_flag) ||
                 (t.base_contact && e.terms.base_contact_flag) ||
                 (t.obstacle_collision && e.terms.obstacle_flag) ||
                 (t.outside_cone && e.terms.outside_cone_flag) || (t.success && e.terms.success);
  e.truncated = !e.terminated && (e.step >= m.scenario.episode_steps || e.diverged);
  m.active = !(e.terminated || e.truncated);
  info = e;
  m.write_observation(obs);
}

Env::Reset Env::reset(std::uint64_t seed) {
  Reset r;
  r.obs.resize(observation_size());
  reset(seed, r.obs, r.info);
  return r;
}

Env::Step Env::step(const Eigen::VectorXf& action) {
  Step s;
  s.obs.resize(observation_size());
  step(action, s.obs, s.info);
  s.reward = s.info.reward;
  s.terminated = s.info.terminated;
  s.truncated = s.info.truncated;
  return s;
}

}  // namespace freefloat::envs
