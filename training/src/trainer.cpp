#include "freefloat/training/trainer.hpp"

#include "freefloat/training/run_files.hpp"

#include "freefloat/actors/collector.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/progress.hpp"
#include "freefloat/envs/model.hpp"
#include "freefloat/learner/ddpg.hpp"
#include "freefloat/learner/replay.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"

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

// Replay insertion plus the episode statistics the progress line shows.
class ReplaySink final : public actors::TransitionSink {
 public:
  ReplaySink(learner::ReplayBuffer& replay, EpisodeLog& log) : replay_(replay), log_(log) {}

  void add(const learner::NStepTransition& t) override {
    replay_.add(t.obs, t.action, t.reward, t.next_obs, t.discount);
    // Hindsight copies carry goals the envs never showed: the normaliser
    // must see them too, or their target entries are scaled by the (zero)
    // spread of a fixed target's (the cluster learner observes every
    // transition it receives, the same rule).
    if (relabelled_observer != nullptr && t.relabelled) {
      relabelled_observer->observe(Eigen::Map<const Eigen::MatrixXf>(t.obs, obs_dim, 1));
    }
  }

  // Set when observations are normalised and the collector relabels.
  learner::Ddpg* relabelled_observer = nullptr;
  int obs_dim = 0;

  void episode_end(const actors::EpisodeSummary& s) override {
    ++episodes_;
    log_.append({.env_steps = env_steps_after_step,
                 .actor = 0,
                 .episode_return = s.episode_return,
                 .length = s.length,
                 .success = s.success,
                 .capture_avoid = s.capture_avoid,
                 .wall_seconds = wall_seconds,
                 .min_d = s.min_d,
                 .min_theta_deg = s.min_theta * 180.0 / M_PI,
                 .diverged = s.diverged});
    recent_.push_back(s);
    if (recent_.size() > kWindow) recent_.pop_front();
  }

  // Set by the loop before each step: what episodes.jsonl records.
  std::int64_t env_steps_after_step = 0;
  double wall_seconds = 0.0;

  std::int64_t episodes() const { return episodes_; }
  // Over the last kWindow training episodes (with exploration noise).
  double recent_success_rate() const {
    return mean([](const auto& s) { return s.success ? 1.0 : 0.0; });
  }
  double recent_return() const {
    return mean([](const auto& s) { return s.episode_return; });
  }
  double recent_min_d() const {
    return mean([](const auto& s) { return s.min_d; });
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
  learner::ReplayBuffer& replay_;
  EpisodeLog& log_;
  std::deque<actors::EpisodeSummary> recent_;
  std::int64_t episodes_ = 0;
};

}  // namespace

RunSummary train_single_process(const TrainConfig& config, const std::string& run_dir,
                                const TrainerHooks& hooks) {
  std::ostream& progress = hooks.progress ? *hooks.progress : std::cerr;
  learner::validate(config.learner);
  if (config.learning_starts < config.learner.batch_size) {
    throw std::invalid_argument("learning_starts (" + std::to_string(config.learning_starts) +
                                ") must be at least the batch size (" +
                                std::to_string(config.learner.batch_size) + ")");
  }
  const fs::path root(run_dir);
  prepare_run_dir(config, run_dir);

  actors::Collector collector(config.scenario, config.collector);
  const int obs_dim = collector.observation_size();
  const int act_dim = collector.action_size();
  learner::Ddpg ddpg(obs_dim, act_dim, config.learner,
                     rate_feedback_indices(config.learner, collector.pool().observation_layout()));
  learner::ReplayBuffer replay(obs_dim, act_dim, replay_options(config.learner));
  EpisodeLog episode_log(run_dir);
  ReplaySink sink(replay, episode_log);
  if (config.learner.normalize_observations && config.collector.hindsight_goals > 0) {
    sink.relabelled_observer = &ddpg;
    sink.obs_dim = collector.observation_size();
  }
  const envs::ModelDescription& model = collector.pool().env(0).model();
  const envs::ObservationLayout& layout = collector.pool().observation_layout();

  std::ofstream metrics((root / "metrics.jsonl").string(), std::ios::app);
  if (!metrics)
    throw std::runtime_error("cannot write '" + (root / "metrics.jsonl").string() + "'");

  const auto act = [&ddpg](const envs::RowMatrixXf& obs, envs::RowMatrixXf& actions) {
    for (Eigen::Index i = 0; i < obs.rows(); ++i)
      ddpg.act(obs.row(i).data(), actions.row(i).data());
  };

  RunSummary summary;
  summary.run_dir = run_dir;
  std::uint64_t version = 0;
  learner::UpdateStats last_stats;
  double owed_updates = 0.0;
  const auto start = Clock::now();
  auto last_report = start;
  std::int64_t last_report_steps = 0, last_report_updates = 0;
  std::int64_t next_eval =
      config.evaluation.every_env_steps > 0 ? config.evaluation.every_env_steps : -1;

  const auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };

  std::int64_t snapshot_env_steps = -1;  // env steps of the newest snapshot
  const auto write_snapshot_and_evaluate = [&]() {
    snapshot_env_steps = collector.env_steps();
    const policy::PolicySnapshot snapshot =
        build_snapshot(ddpg, model, layout, config,
                       {.version = ++version,
                        .env_steps = static_cast<std::uint64_t>(collector.env_steps()),
                        .run_id = root.filename().string()});
    const std::string path = write_snapshot(run_dir, snapshot);
    evaluator::EvalSummary eval = evaluate_snapshot(snapshot, config);
    write_evaluation(run_dir, version, eval);
    const BestUpdate best = update_best_snapshot(run_dir, snapshot, eval);
    metrics << evaluation_jsonl(version, collector.env_steps(), ddpg.updates(), elapsed(), eval)
            << "\n"
            << std::flush;
    progress << "[eval] policy " << version << " at " << collector.env_steps()
             << " env steps: success " << std::fixed << std::setprecision(1)
             << 100.0 * eval.success_rate << " %, capture+avoid " << 100.0 * eval.capture_avoid_rate
             << " %, min d " << std::setprecision(3) << eval.min_d_mean << " m, min theta "
             << std::setprecision(1) << eval.min_theta_deg_mean << " deg (" << eval.episodes
             << " episodes)" << (best.is_best ? "; best so far (snapshots/best)" : "") << "\n";
    summary.final_snapshot = path;
    summary.final_evaluation = std::move(eval);
  };

  const auto report = [&](bool force) {
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_report).count();
    if (!force && since < config.report_seconds) return;
    const double steps_rate = since > 0 ? (collector.env_steps() - last_report_steps) / since : 0.0;
    const double update_rate = since > 0 ? (ddpg.updates() - last_report_updates) / since : 0.0;
    nlohmann::json line = {{"event", "progress"},
                           {"wall_s", elapsed()},
                           {"env_steps", collector.env_steps()},
                           {"updates", ddpg.updates()},
                           {"episodes", sink.episodes()},
                           {"replay_size", replay.size()},
                           {"env_steps_per_s", steps_rate},
                           {"updates_per_s", update_rate},
                           {"train_success_rate", sink.recent_success_rate()},
                           {"train_return_mean", sink.recent_return()},
                           {"train_min_d_mean", sink.recent_min_d()},
                           {"critic_loss", last_stats.critic_loss},
                           {"mean_q", last_stats.mean_q},
                           {"actor_loss", last_stats.actor_loss}};
    metrics << line.dump() << "\n" << std::flush;
    progress << std::fixed << std::setprecision(0) << "[train] " << elapsed() << " s  env steps "
             << collector.env_steps();
    if (config.max_env_steps > 0) {
      progress << "/" << config.max_env_steps;
    }
    progress << "  updates " << ddpg.updates() << "  episodes " << sink.episodes()
             << "  success(last 100) " << std::setprecision(1) << 100.0 * sink.recent_success_rate()
             << " %  return " << std::setprecision(2) << sink.recent_return() << "  "
             << std::setprecision(0) << steps_rate << " steps/s  " << update_rate << " updates/s";
    if (const double eta = common::remaining_seconds(collector.env_steps(), config.max_env_steps,
                                                     steps_rate, elapsed(), config.max_minutes);
        eta >= 0) {
      progress << "  ETA " << common::format_duration(eta);
    }
    progress << "\n" << std::flush;
    last_report = now;
    last_report_steps = collector.env_steps();
    last_report_updates = ddpg.updates();
  };

  progress << "[train] run directory " << run_dir << ": scenario " << config.scenario.name
           << " (model " << model.name << ", " << obs_dim << " observations, " << act_dim
           << " actions), " << config.collector.envs << " envs, seed " << config.seed << "\n";
  bool episodes_failing = false;
  while (true) {
    if (config.max_env_steps > 0 && collector.env_steps() >= config.max_env_steps) break;
    if (config.max_minutes > 0 && elapsed() >= 60.0 * config.max_minutes) break;
    if (hooks.stop && hooks.stop->load()) {
      summary.stopped_early = true;
      break;
    }
    if (config.learner.normalize_observations) ddpg.observe(collector.observations().transpose());
    sink.env_steps_after_step = collector.env_steps() + collector.envs();
    sink.wall_seconds = elapsed();
    collector.step(act, sink);
    if (!episode_log.flush() && !episodes_failing) {
      episodes_failing = true;  // said once; the records are counted
      progress << "[train] " << episode_log.path()
               << ": cannot write (disk full?); training goes on, episode records are lost\n";
    }
    if (replay.size() >= config.learning_starts) {
      owed_updates += config.updates_per_env_step * collector.envs();
      while (owed_updates >= 1.0) {
        last_stats = ddpg.update_from(replay);
        owed_updates -= 1.0;
      }
    }
    if (next_eval > 0 && collector.env_steps() >= next_eval) {
      write_snapshot_and_evaluate();
      next_eval += config.evaluation.every_env_steps;
    }
    report(false);
  }
  report(true);
  // The final snapshot, unless the last evaluation interval just wrote it.
  if (snapshot_env_steps != collector.env_steps()) write_snapshot_and_evaluate();

  summary.env_steps = collector.env_steps();
  summary.updates = ddpg.updates();
  summary.episodes = sink.episodes();
  summary.wall_seconds = elapsed();
  summary.final_policy_version = version;
  const auto& e = summary.final_evaluation;
  nlohmann::json final_json = {{"run_dir", run_dir},
                               {"env_steps", summary.env_steps},
                               {"updates", summary.updates},
                               {"episodes", summary.episodes},
                               {"wall_s", summary.wall_seconds},
                               {"stopped_early", summary.stopped_early},
                               {"final_policy_version", version},
                               {"final_snapshot", summary.final_snapshot},
                               {"final_evaluation", nlohmann::json::parse(evaluator::to_json(e))}};
  common::write_file_atomically((root / "summary.json").string(), final_json.dump(2) + "\n");
  progress << "[train] done: " << summary.env_steps << " env steps, " << summary.updates
           << " updates, " << summary.episodes << " episodes in " << std::setprecision(0)
           << summary.wall_seconds
           << " s\n[train] newest snapshot: " << (root / "snapshots" / "latest").string()
           << "\n[train] best snapshot: " << describe_best(run_dir)
           << "\n[train] metrics: " << (root / "metrics.jsonl").string() << "\n";
  return summary;
}

}  // namespace freefloat::training
