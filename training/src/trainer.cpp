#include "freefloat/training/trainer.hpp"

#include "freefloat/training/run_files.hpp"

#include "freefloat/actors/collector.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/progress.hpp"
#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/learner/ddpg.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/learner_loop.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>

namespace freefloat::training {

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

// The collector's output into the learner loop, plus the recent episode
// figures the progress line shows.
class LoopSink final : public actors::TransitionSink {
 public:
  explicit LoopSink(LearnerLoop& loop) : loop_(loop) {}

  void add(const actors::NStepTransition& t) override {
    loop_.insert(t.obs, t.action, t.reward, t.next_obs, t.discount);
    // Hindsight copies carry goals the envs never showed: the normaliser
    // must see them too, or their target entries are scaled by the (zero)
    // spread of a fixed target's (the cluster learner observes every
    // transition it receives, the same rule).
    if (t.relabelled) loop_.observe(Eigen::Map<const Eigen::MatrixXf>(t.obs, obs_dim, 1));
  }
  int obs_dim = 0;

  void episode_end(const actors::EpisodeSummary& s) override {
    loop_.episode_end({.actor = 0,
                       .episode_return = s.episode_return,
                       .length = s.length,
                       .success = s.success,
                       .capture_avoid = s.capture_avoid,
                       .min_d = s.min_d,
                       .min_theta_deg = s.min_theta * 180.0 / M_PI,
                       .diverged = s.diverged});
    recent_.push_back(s);
    if (recent_.size() > kWindow) recent_.pop_front();
  }

  double recent_return() const {
    return mean([](const auto& s) { return s.episode_return; });
  }

 private:
  static constexpr std::size_t kWindow = 100;
  template <typename F>
  double mean(F f) const {
    if (recent_.empty()) return 0.0;
    double sum = 0.0;
    for (const auto& s : recent_) sum += f(s);
    return sum / static_cast<double>(recent_.size());
  }
  LearnerLoop& loop_;
  std::deque<actors::EpisodeSummary> recent_;
};

// Scores each snapshot on the run's fixed suite as the loop writes it:
// eval/policy-<N>.json, snapshots/best, an "evaluation" line in metrics.jsonl
// and an [eval] line on the progress stream.
class InlineEvaluator {
 public:
  InlineEvaluator(const TrainConfig& config, std::ostream& progress)
      : config_(config), progress_(progress) {}

  void evaluate(LearnerLoop& loop, const policy::PolicySnapshot& snapshot, const std::string& path,
                const LearnerLoopCounters& k) {
    const std::uint64_t version = snapshot.metadata.policy_version;
    evaluator::EvalSummary eval = evaluate_snapshot(snapshot, config_);
    const BestUpdate best = loop.record_evaluation(snapshot, eval);
    progress_ << "[eval] policy " << version << " at " << k.env_steps << " env steps: success "
              << std::fixed << std::setprecision(1) << 100.0 * eval.success_rate
              << " %, capture+avoid " << 100.0 * eval.capture_avoid_rate << " %, min d "
              << std::setprecision(3) << eval.min_d_mean << " m, min theta " << std::setprecision(1)
              << eval.min_theta_deg_mean << " deg (" << eval.episodes << " episodes)"
              << (best.is_best ? "; best so far (snapshots/best)" : "") << "\n";
    last_path = path;
    last_version = version;
    last = std::move(eval);
  }

  std::string last_path;
  std::uint64_t last_version = 0;
  evaluator::EvalSummary last;

 private:
  const TrainConfig& config_;
  std::ostream& progress_;
};

// The progress line every report_seconds (a line on the progress stream).
class ProgressLine {
 public:
  ProgressLine(const TrainConfig& config, std::ostream& out, std::int64_t max_env_steps,
               double max_minutes)
      : config_(config), out_(out), max_env_steps_(max_env_steps), max_minutes_(max_minutes) {}

  void maybe_print(const LearnerLoop& loop, const LoopSink& sink, bool force) {
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (!force && since < config_.report_seconds) return;
    const LearnerLoopCounters k = loop.counters();
    const double steps_rate = since > 0 ? (k.env_steps - last_steps_) / since : 0.0;
    const double update_rate = since > 0 ? (k.updates - last_updates_) / since : 0.0;
    out_ << std::fixed << std::setprecision(0) << "[train] " << k.wall_seconds << " s  env steps "
         << k.env_steps;
    if (max_env_steps_ > 0) out_ << "/" << max_env_steps_;
    out_ << "  updates " << k.updates << "  episodes " << k.episodes << "  success(last 100) "
         << std::setprecision(1) << 100.0 * loop.recent_success_rate() << " %  return "
         << std::setprecision(2) << sink.recent_return() << "  " << std::setprecision(0)
         << steps_rate << " steps/s  " << update_rate << " updates/s";
    if (const double eta = common::remaining_seconds(k.env_steps, max_env_steps_, steps_rate,
                                                     k.wall_seconds, max_minutes_);
        eta >= 0) {
      out_ << "  ETA " << common::format_duration(eta);
    }
    out_ << "\n" << std::flush;
    last_ = now;
    last_steps_ = k.env_steps;
    last_updates_ = k.updates;
  }

 private:
  const TrainConfig& config_;
  std::ostream& out_;
  const std::int64_t max_env_steps_;
  const double max_minutes_;
  Clock::time_point last_ = Clock::now();
  std::int64_t last_steps_ = 0, last_updates_ = 0;
};

// A resumed run's collector must not replay the episodes it already saw.
actors::CollectorOptions collector_options(const TrainConfig& config, std::uint32_t resumes) {
  actors::CollectorOptions c = config.collector;
  if (resumes > 0) c.seed = common::derive_seed(c.seed, resumes);
  return c;
}

}  // namespace

RunSummary train_single_process(const TrainConfig& config, const std::string& run_dir,
                                const TrainerOptions& options) {
  std::ostream& progress = options.progress ? *options.progress : std::cerr;
  const envs::Env probe(config.scenario);  // what the snapshots record
  LearnerLoop loop(config,
                   {.run_dir = run_dir,
                    .resume = options.resume,
                    .max_env_steps = options.max_env_steps,
                    .max_minutes = options.max_minutes,
                    .log = &progress,
                    .log_tag = "[train]"},
                   probe.model(), probe.observation_layout());
  actors::Collector collector(config.scenario, collector_options(config, loop.resumes()));
  LoopSink sink(loop);
  sink.obs_dim = collector.observation_size();
  InlineEvaluator evaluator(config, progress);
  loop.on_snapshot = [&](const policy::PolicySnapshot& s, const std::string& path) {
    evaluator.evaluate(loop, s, path, loop.counters());
  };
  const std::int64_t max_env_steps = options.max_env_steps.value_or(config.max_env_steps);
  ProgressLine line(config, progress, max_env_steps,
                    options.max_minutes.value_or(config.max_minutes));
  learner::Ddpg& ddpg = loop.ddpg();
  const auto act = [&ddpg](const envs::RowMatrixXf& obs, envs::RowMatrixXf& actions) {
    for (Eigen::Index i = 0; i < obs.rows(); ++i)
      ddpg.act(obs.row(i).data(), actions.row(i).data());
  };

  progress << "[train] run directory " << run_dir << ": scenario " << config.scenario.name
           << " (model " << probe.model().name << ", " << collector.observation_size()
           << " observations, " << collector.action_size() << " actions), " << config.collector.envs
           << " envs, seed " << config.seed << "\n";
  loop.start();
  bool stopped_early = false;
  std::int64_t curriculum_raises = 0;
  while (!loop.budget_reached()) {
    if (options.stop && options.stop->load()) {
      stopped_early = true;
      break;
    }
    loop.observe(collector.observations().transpose());
    const std::int64_t before = collector.env_steps();
    collector.step(act, sink);
    loop.add_env_steps(collector.env_steps() - before);
    loop.flush_episodes();
    loop.run_updates(std::chrono::hours(1));  // all the limiter allows: one thread does both
    loop.tick();
    if (collector.curriculum_raises() > curriculum_raises) {
      curriculum_raises = collector.curriculum_raises();
      progress << "[train] training curriculum: target orientation at "
               << static_cast<int>(collector.curriculum_level() * 100.0 + 0.5)
               << " % of its range after " << collector.episodes() << " episodes\n";
    }
    line.maybe_print(loop, sink, false);
  }
  line.maybe_print(loop, sink, true);
  const LearnerLoopSummary done = loop.finish(stopped_early, [&evaluator] {
    return nlohmann::json{
        {"final_evaluation", nlohmann::json::parse(evaluator::to_json(evaluator.last))},
        {"final_snapshot", evaluator.last_path},
        {"final_policy_version", evaluator.last_version}}
        .dump();
  });

  RunSummary summary;
  summary.run_dir = run_dir;
  summary.env_steps = done.counters.env_steps;
  summary.updates = done.counters.updates;
  summary.episodes = done.counters.episodes;
  summary.wall_seconds = done.wall_seconds;
  summary.final_policy_version = evaluator.last_version;
  summary.final_snapshot = evaluator.last_path;
  summary.final_evaluation = evaluator.last;
  summary.stopped_early = stopped_early;
  summary.resumes = done.counters.resumes;
  progress << "[train] done: " << summary.env_steps << " env steps, " << summary.updates
           << " updates, " << summary.episodes << " episodes in " << std::setprecision(0)
           << summary.wall_seconds << " s\n[train] newest snapshot: "
           << (fs::path(run_dir) / "snapshots" / "latest").string()
           << "\n[train] best snapshot: " << describe_best(run_dir)
           << "\n[train] checkpoint: " << done.final_checkpoint
           << "\n[train] metrics: " << (fs::path(run_dir) / "metrics.jsonl").string() << "\n";
  return summary;
}

}  // namespace freefloat::training
