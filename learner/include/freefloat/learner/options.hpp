// Every setting of the learner, with its default and where it comes from.
// Load from the `learner:` block of a training config with
// load_learner_options(); unknown keys are rejected there.
#pragma once

#include <freefloat/common/config.hpp>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace freefloat::learner {

enum class Algorithm { kDdpg, kTd3 };
enum class NoiseKind { kGaussian, kOrnsteinUhlenbeck };

struct LearnerOptions {
  // ---- networks and DDPG (spec §6, Tables 5.2/5.4/5.7, Table 4.1) ----
  std::vector<int> hidden = {400, 300};    // hidden layer widths of actor and critic (spec §6)
  Algorithm algorithm = Algorithm::kDdpg;  // kTd3: Fujimoto et al. 2018 (twin critics)
  double gamma = 0.99;                     // discount (spec §6)
  double tau = 0.001;                      // soft target update (spec §6)
  double actor_lr = 1e-3;                  // Adam step size of the actor (spec §6: 0.001)
  double critic_lr = 1e-3;                 // Adam step size of the critic (spec §6: 0.001)
  double adam_beta1 = 0.9;                 // Adam moment decays (Kingma & Ba defaults)
  double adam_beta2 = 0.999;
  double adam_epsilon = 1e-8;
  double grad_clip_norm = 0.0;  // clip each network's gradient to this L2 norm; 0 = off
  // Actor loss -Q(s, mu(s)) + actor_action_l2 * mean_k(mu_k(s)^2) (the
  // action_l2 of OpenAI's HER/DDPG): keeps a deterministic actor off the
  // tanh saturation it otherwise climbs into (docs/learning.md). 0 = Table 4.1.
  double actor_action_l2 = 0.0;
  // Policy averaging: the policy that acts and is published (act(),
  // export_actor(), so actors, snapshots, evaluator and bridge) is an
  // exponential moving average of the trained actor, a <- a + rho (actor -
  // a) after every actor step, rho = policy_average_tau (1/rho actor steps
  // of memory); the critic and the actor's own gradient steps are
  // unchanged. Why: the trained actor of a late run swings between
  // evaluations (success 100 % / 0 % / 100 % on the same suite); its average
  // keeps what the recent steps agree on (docs/learning.md, "Policy
  // averaging"). 0 = off (Table 4.1: the trained actor itself).
  double policy_average_tau = 0.0;
  double final_layer_init = 3e-3;  // last-layer init range (Lillicrap et al.)
  int batch_size = 128;            // minibatch (spec §6)

  // ---- replay ----
  std::int64_t replay_capacity = 50000;    // spec §6 (the dissertation's 50 000; larger allowed)
  bool prioritized_replay = false;         // proportional PER (Schaul et al. 2016)
  double per_alpha = 0.6;                  // priority exponent
  double per_beta_start = 0.4;             // importance-weight exponent at update 0 ...
  std::int64_t per_beta_updates = 100000;  // ... annealed linearly to 1 over this many updates
  double per_epsilon = 1e-6;               // added to |TD error|
  int n_step = 1;                          // n-step returns; 1 = Table 4.1's one-step target

  // ---- TD3 (used when algorithm == kTd3; Fujimoto et al. defaults) ----
  int td3_policy_delay = 2;       // critic updates per actor (and target) update
  double td3_target_noise = 0.2;  // std of the target-policy smoothing noise
  double td3_noise_clip = 0.5;    // smoothing noise clipped to +-this

  // ---- exploration (applied by whoever acts; actions in [-1, 1]) ----
  NoiseKind noise = NoiseKind::kGaussian;  // spec §6: "exploration noise on actions"
  double noise_sigma = 0.1;                // Gaussian std, or OU sigma
  double ou_theta = 0.15;                  // OU mean reversion (Lillicrap et al.)
  double ou_dt = 1.0;                      // OU time step in units of control steps
  // Per-action-dimension factor on the exploration noise and on TD3's target
  // smoothing noise (and its clip); empty = 1 for every dimension, else one
  // value in [0, 1] per action. Why: one sigma in normalised action units is
  // a very different kick per joint (ffsm6's wrist roll J6 turns 13 000x
  // faster per N m than the shoulder J2, docs/learning.md), so a sigma that
  // explores the shoulder spins the wrist.
  std::vector<double> action_noise_scale;
  // Per-action factor in [0, 1] on the initial values and the Adam step of
  // the actor's last layer (the weights and bias that make action j), as if
  // that layer were g_j * V; empty = 1 for every action.
  // A factor g makes that action's output g times finer-grained under
  // Adam's scale-free steps: a preconditioner for joints whose torque unit is
  // far stronger than the others' (ffsm6's J6, docs/learning.md), without
  // changing the network, the snapshot or the [-1, 1] action range.
  std::vector<double> actor_output_step_scale;
  // Joint-rate feedback as part of the policy (policy::RateFeedback,
  // docs/learning.md "Rate feedback in the policy"): action_k =
  // clamp(tanh_k - g_k * dq_k, -1, 1), g_k in action units per rad/s of
  // joint k's rate, one finite g_k >= 0 per action; empty = off (spec §6's
  // plain tanh actor). Why: ffsm6's wrist roll turns so fast per N m that a
  // held pose needs damping the network only learns late if at all; a fixed
  // damping term under the learned part makes "stay on the target" the
  // default rather than a skill. The learner trains through it (TD3 target,
  // actor step; straight-through gradient at the clamp) and writes it into
  // every snapshot, so actors, evaluator and bridge run the same function.
  std::vector<double> joint_rate_feedback;
  // Decision interval K (policy::Controller, docs/learning.md "The decision
  // interval"): the policy decides every K control steps and its decision
  // (the network's output plus exploration noise) is held for K steps, while
  // the physics and the rate feedback still step every 25 ms. The learner
  // then learns over decisions: one replay transition per decision with the
  // mean reward of its control steps, gamma (and n_step) per decision, and
  // the critic judges the held decision -- the rate feedback acting inside
  // the hold belongs to the environment, not to the learner's action. Why: at
  // 25 ms one action moves d by far less than the critic's error, and the
  // horizon 1 / (1 - gamma) covers 2.5 s of a 10 s episode; K decisions
  // apart, both grow K-fold. Written into every snapshot, honoured by
  // actors, evaluator, `evaluate`, the C export and the bridge. 1 = spec §6's
  // action every control step.
  int decision_interval = 1;

  // ---- observation normalisation ----
  bool normalize_observations = false;  // running mean/std from inserted observations
  double observation_clip = 5.0;        // normalised values clipped to +-this
  // Samples the statistics remember (0 = all, for ever). Why: a policy that
  // spins a joint early sets that input's spread for the rest of the run
  // (ffsm6: J6 rate stddev 387 rad/s), so later rates of tens of rad/s
  // reach the networks as ~0.1; with a window the scales follow the data.
  double normalizer_window = 0.0;

  // ---- execution ----
  int threads = 1;         // threads per update (1 or 2 useful on this 2-core VM)
  std::uint64_t seed = 0;  // network init, replay sampling and TD3 noise derive from it
};

// Reads the keys of `map` (all optional; names as the fields above, with
// `algorithm: ddpg|td3` and `noise: gaussian|ou`), checks ranges, and calls
// map.finish() so a misspelt key is an error naming it.
LearnerOptions load_learner_options(const common::ConfigMap& map);

// A per-action factor list (action_noise_scale, actor_output_step_scale) for
// an action of act_dim entries: all 1 when `factors` is empty; throws
// std::invalid_argument naming `name` when its length is not act_dim.
std::vector<double> resolve_per_action(const std::vector<double>& factors, std::string_view name,
                                       int act_dim);

// Throws std::invalid_argument naming the first field out of range; for
// options built in code (load_learner_options checks the same ranges).
void validate(const LearnerOptions& options);

}  // namespace freefloat::learner
