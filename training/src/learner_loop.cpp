#include "freefloat/training/learner_loop.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/learner/rate_limiter.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/snapshot_retention.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace freefloat::training {

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

void validate_loop_inputs(const TrainConfig& config, const LearnerLoopOptions& o) {
  learner::validate(config.learner);
  if (o.publish_every_updates < 1)
    throw std::invalid_argument("publish_every_updates must be >= 1, got " +
                                std::to_string(o.publish_every_updates));
  if (config.learning_starts < config.learner.batch_size) {
    throw std::invalid_argument("learning_starts (" + std::to_string(config.learning_starts) +
                                ") must be at least the batch size (" +
                                std::to_string(config.learner.batch_size) + ")");
  }
}

// The learner's own series in the registry (docs/operations.md, "Metrics").
struct LoopMetrics {
  explicit LoopMetrics(metrics::MetricsRegistry& m)
      : env_steps(m.counter("freefloat_learner_env_steps_total",
                            "Env steps reported by actors (whole run).")),
        received(m.counter("freefloat_learner_transitions_received_total",
                           "Transitions accepted at ingest.")),
        updates(
            m.counter("freefloat_learner_updates_total", "Learner updates applied (whole run).")),
        episodes(
            m.counter("freefloat_learner_episodes_total", "Training episodes reported by actors.")),
        diverged(m.counter("freefloat_learner_episodes_diverged_total",
                           "Training episodes the env cut short because the physics ran away "
                           "(whole run).")),
        replay(m.gauge("freefloat_learner_replay_size", "Transitions in the replay buffer.")),
        version(m.gauge("freefloat_learner_weights_version", "Newest published weights.")),
        lag(m.gauge("freefloat_learner_ingest_lag_updates",
                    "Learner updates since the weights that acted in the newest accepted batch "
                    "were published (how stale the incoming data is).")),
        critic(m.gauge("freefloat_learner_critic_loss", "Critic loss of the last update.")),
        actor_loss(m.gauge("freefloat_learner_actor_loss", "Actor loss of the last update.")),
        mean_q(m.gauge("freefloat_learner_mean_q", "Mean Q of the last update batch.")),
        success(m.gauge("freefloat_learner_train_success_ratio",
                        "Success rate of the last 100 training episodes (with noise).")),
        busy(m.gauge("freefloat_learner_update_busy_ratio",
                     "Share of wall time spent in updates over the last ~2 s (near 1: the "
                     "learner is the bottleneck; lower: it waits for the actors' data).")),
        checkpoints(m.counter("freefloat_learner_checkpoints_total",
                              "Checkpoints written by this process.")),
        undone(m.counter("freefloat_learner_updates_undone_total",
                         "Updates whose loss was not finite, undone by restoring the learner "
                         "state of at most ~1 s before.")),
        snapshot_failures(m.counter("freefloat_learner_write_failures_total",
                                    "Periodic files that could not be written (training goes "
                                    "on; the next interval tries again), by file.",
                                    {{"file", "snapshot"}})),
        checkpoint_failures(m.counter("freefloat_learner_write_failures_total",
                                      "Periodic files that could not be written (training goes "
                                      "on; the next interval tries again), by file.",
                                      {{"file", "checkpoint"}})),
        last_checkpoint(m.gauge("freefloat_learner_last_checkpoint_timestamp_seconds",
                                "Unix time of this process's newest checkpoint (0: none yet).")),
        free_bytes(m.gauge("freefloat_learner_run_dir_free_bytes",
                           "Bytes free to this process on the run directory's file system "
                           "(snapshots, checkpoints, metrics and episode records go there).")) {}
  metrics::Counter& env_steps;
  metrics::Counter& received;
  metrics::Counter& updates;
  metrics::Counter& episodes;
  metrics::Counter& diverged;
  metrics::Gauge& replay;
  metrics::Gauge& version;
  metrics::Gauge& lag;
  metrics::Gauge& critic;
  metrics::Gauge& actor_loss;
  metrics::Gauge& mean_q;
  metrics::Gauge& success;
  metrics::Gauge& busy;
  metrics::Counter& checkpoints;
  metrics::Counter& undone;
  metrics::Counter& snapshot_failures;
  metrics::Counter& checkpoint_failures;
  metrics::Gauge& last_checkpoint;
  metrics::Gauge& free_bytes;
};

// Below this the learner says once that the run directory is filling up.

// Inserts are env steps; learning_starts counts decisions (the replay's
// transitions without hindsight copies), each decision_interval env steps.
learner::RateLimiterOptions limiter_options(const TrainConfig& config) {
  const double r = config.updates_per_env_step;
  return {.updates_per_insert = r,
          .min_size_to_update = config.learning_starts * config.learner.decision_interval,
          .error_buffer = std::max(100.0, 2.0 * r)};
}

}  // namespace

struct LearnerLoop::Impl {
  Impl(const TrainConfig& c, LearnerLoopOptions o, const envs::ModelDescription& mdl,
       const envs::ObservationLayout& lay)
      : config((validate_loop_inputs(c, o), c)),
        options(std::move(o)),
        log(options.log ? *options.log : std::cerr),
        model(mdl),
        layout(lay),
        run_id((prepare_run_dir(config, options.run_dir), run_id_of(options.run_dir))),
        ddpg(layout.size(), model.joint_count(), config.learner,
             rate_feedback_indices(config.learner, layout)),
        replay(layout.size(), model.joint_count(), replay_options(config.learner)),
        limiter(limiter_options(config)),
        series(registry),
        jsonl((fs::path(options.run_dir) / "metrics.jsonl").string(), registry,
              std::chrono::milliseconds(static_cast<std::int64_t>(1000.0 * config.report_seconds))),
        episode_log(options.run_dir),
        retention(options.run_dir, config.snapshots, config.evaluation.every_env_steps),
        next_snapshot(config.evaluation.every_env_steps > 0 ? config.evaluation.every_env_steps
                                                            : -1),
        max_env_steps(options.max_env_steps.value_or(config.max_env_steps)),
        max_minutes(options.max_minutes.value_or(config.max_minutes)),
        published_at(kPublishedKept) {
    if (options.resume) resume();
  }

  void resume();
  void update_once();
  void check_state();  // keeps the state as last_good, or undoes back to it
  void undo(const std::string& why);
  void publish();
  void snapshot();
  void checkpoint();
  void write_metrics();
  void check_free_disk();
  // Runs a periodic write; a failure is counted and logged (once until one
  // succeeds again), never thrown: training does not stop for a full disk.
  template <class Write>
  void write_periodic(const char* what, std::int64_t& failures, metrics::Counter& counter,
                      bool& failing, Write write);
  double wall_now() const { return wall_offset + seconds_since(started); }
  policy::PolicySnapshot current_snapshot() const {
    return build_snapshot(ddpg, model, layout, config,
                          {.version = c.weights_version,
                           .env_steps = static_cast<std::uint64_t>(c.env_steps),
                           .run_id = run_id});
  }
  double success_rate() const {
    if (recent_success.empty()) return 0.0;
    double s = 0;
    for (bool b : recent_success) s += b ? 1.0 : 0.0;
    return s / static_cast<double>(recent_success.size());
  }

  const TrainConfig config;
  const LearnerLoopOptions options;
  std::ostream& log;
  const envs::ModelDescription model;
  const envs::ObservationLayout layout;
  const std::string run_id;
  learner::Ddpg ddpg;
  learner::ReplayBuffer replay;
  learner::RateLimiter limiter;
  metrics::MetricsRegistry registry;
  LoopMetrics series;
  metrics::MetricsJsonlWriter jsonl;
  EpisodeLog episode_log;
  SnapshotRetention retention;

  LearnerLoopCounters c;
  std::int64_t next_snapshot;
  const std::int64_t max_env_steps;
  const double max_minutes;
  std::deque<bool> recent_success;
  learner::UpdateStats stats;
  std::int64_t last_publish_updates = 0;
  std::int64_t last_snapshot_env_steps = -1;
  std::string last_snapshot_path, last_checkpoint_path, resumed_path;
  double wall_offset = 0.0;  // learner time of earlier invocations of this run
  Clock::time_point started = Clock::now();
  Clock::time_point last_checkpoint = Clock::now();
  // Counter values already added to the metrics (they only grow).
  std::int64_t env_steps_reported = 0, updates_reported = 0, transitions_reported = 0,
               episodes_reported = 0, diverged_reported = 0;
  // Time in updates per window, for the busy ratio.
  double update_seconds = 0.0;
  Clock::time_point busy_window_start = Clock::now();
  double busy = 0.0;
  bool metrics_failing = false, episodes_failing = false;
  Clock::time_point disk_checked{};
  bool disk_low = false;
  bool snapshots_failing = false, checkpoints_failing = false;
  // Updates at which each recent version was published (the ingest lag): a
  // fixed ring indexed by version, no allocation per publish; a slot holds
  // the version it was written for, so an overwritten one is not read.
  static constexpr std::size_t kPublishedKept = 4096;
  struct Published {
    std::uint64_t version = 0;
    std::int64_t updates = 0;
  };
  std::vector<Published> published_at;
  // The newest learner state found finite, checked about once a second
  // (an undone update goes back to it).
  learner::DdpgState last_good;
  Clock::time_point last_good_saved;
  std::function<void(const policy::PolicySnapshot&, std::uint64_t)>* on_publish = nullptr;
  std::function<void(const policy::PolicySnapshot&, const std::string&)>* on_snapshot = nullptr;
};

void LearnerLoop::Impl::resume() {
  const LoadedCheckpoint loaded = load_latest_checkpoint(options.run_dir);
  for (const auto& r : loaded.refused)
    log << options.log_tag << " refused a checkpoint: " << r << "; using an older one\n";
  const LearnerCheckpoint& k = loaded.checkpoint;
  const int obs_dim = layout.size();
  const int act_dim = model.joint_count();
  if (k.run_id != run_id || k.config_hash != config_hash(config) || k.obs_dim != obs_dim ||
      k.act_dim != act_dim) {
    throw std::runtime_error(loaded.path + " belongs to run '" + k.run_id + "' (config " +
                             k.config_hash + ", " + std::to_string(k.obs_dim) + " obs, " +
                             std::to_string(k.act_dim) + " actions), not to this run '" + run_id +
                             "' (config " + config_hash(config) + ", " + std::to_string(obs_dim) +
                             " obs, " + std::to_string(act_dim) +
                             " actions): resume with the run's own RUN_DIR/config.yaml");
  }
  ddpg.restore_state(k.learner);
  // Without replay in the checkpoint the limiter starts afresh: updates wait
  // for learning_starts new transitions, then keep the ratio again.
  if (k.replay) {
    replay.restore_state(*k.replay);
    limiter.restore({.inserts = k.counters.limiter_inserts, .updates = k.counters.limiter_updates});
  }
  const CheckpointCounters& n = k.counters;
  c.env_steps = n.env_steps;
  c.transitions = n.transitions;
  c.episodes = n.episodes;
  c.episodes_diverged = n.episodes_diverged;
  c.updates = ddpg.updates();
  // Versions only grow: above the checkpoint's and every snapshot on disk
  // (a killed learner may have written some after its last checkpoint).
  c.weights_version = std::max(
      n.weights_version, highest_policy_version(fs::path(options.run_dir) / "snapshots", ".pb"));
  c.latest_snapshot_version = n.latest_snapshot_version;
  c.resumes = n.resumes + 1;
  if (n.next_snapshot_env_steps > 0) next_snapshot = n.next_snapshot_env_steps;
  wall_offset = n.wall_seconds;
  for (bool b : n.recent_success) recent_success.push_back(b);
  last_publish_updates = ddpg.updates();
  resumed_path = loaded.path;
  log << options.log_tag << " resumed from " << loaded.path << " (resume " << c.resumes
      << "): " << c.env_steps << " env steps, " << ddpg.updates() << " updates, weights version "
      << c.weights_version << ", replay "
      << (k.replay ? "restored" : "empty (not in the checkpoint)") << "\n"
      << options.log_tag << " budget over the whole run: "
      << (max_env_steps > 0 ? std::to_string(max_env_steps) + " env steps"
                            : std::string("no env-step limit"))
      << ", "
      << (max_minutes > 0 ? std::to_string(max_minutes) + " learner minutes"
                          : std::string("no time limit"))
      << " (so far " << c.env_steps << " env steps, " << wall_offset / 60.0 << " minutes)\n"
      << std::flush;
}

void LearnerLoop::Impl::publish() {
  // Every published version and snapshot is a checked one: actors act on
  // it and the evaluator scores it. (A copy of the state per publish, about
  // one per 100 updates.)
  check_state();
  ++c.weights_version;
  published_at[c.weights_version % kPublishedKept] = {c.weights_version, ddpg.updates()};
  series.version.set(static_cast<double>(c.weights_version));
  last_publish_updates = ddpg.updates();
  if (on_publish != nullptr && *on_publish) (*on_publish)(current_snapshot(), c.weights_version);
}

void LearnerLoop::Impl::snapshot() {
  if (ddpg.updates() != last_publish_updates || c.weights_version == 0) publish();
  // Nothing new since the last snapshot (the run ended right on an
  // evaluation interval): the file is there, and evaluating it again is waste.
  if (c.latest_snapshot_version == c.weights_version && c.env_steps == last_snapshot_env_steps &&
      !last_snapshot_path.empty())
    return;
  const policy::PolicySnapshot s = current_snapshot();
  last_snapshot_path = write_snapshot(options.run_dir, s);
  c.latest_snapshot_version = c.weights_version;
  last_snapshot_env_steps = c.env_steps;
  log << options.log_tag << " snapshot " << last_snapshot_path << " at " << c.env_steps
      << " env steps, " << ddpg.updates() << " updates, ingest lag " << series.lag.value()
      << " updates\n"
      << std::flush;
  if (on_snapshot != nullptr && *on_snapshot) (*on_snapshot)(s, last_snapshot_path);
  retention.written(s.metadata.policy_version, s.metadata.env_steps);
}

void LearnerLoop::Impl::checkpoint() {
  check_state();  // a checkpoint never keeps a diverged state
  LearnerCheckpoint k;
  k.run_id = run_id;
  k.config_hash = config_hash(config);
  k.obs_dim = layout.size();
  k.act_dim = model.joint_count();
  CheckpointCounters& n = k.counters;
  n.env_steps = c.env_steps;
  n.transitions = c.transitions;
  n.episodes = c.episodes;
  n.episodes_diverged = c.episodes_diverged;
  n.weights_version = c.weights_version;
  n.latest_snapshot_version = c.latest_snapshot_version;
  n.next_snapshot_env_steps = next_snapshot;
  n.wall_seconds = wall_now();
  const auto counts = limiter.counts();
  n.limiter_inserts = counts.inserts;
  n.limiter_updates = counts.updates;
  n.recent_success.assign(recent_success.begin(), recent_success.end());
  n.resumes = c.resumes;
  k.learner = ddpg.save_state();
  if (config.checkpoint.replay) k.replay = replay.save_state();
  last_checkpoint_path = write_checkpoint(options.run_dir, k, config.checkpoint.keep);
  last_checkpoint = Clock::now();
  series.checkpoints.inc();
  series.last_checkpoint.set(
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
}

template <class Write>
void LearnerLoop::Impl::write_periodic(const char* what, std::int64_t& failures,
                                       metrics::Counter& counter, bool& failing, Write write) {
  try {
    write();
  } catch (const std::exception& e) {
    ++failures;
    counter.inc();
    if (!failing) {
      log << options.log_tag << " cannot write the " << what << ": " << e.what()
          << "; training goes on and tries again at the next one (counted in "
             "freefloat_learner_write_failures_total)\n"
          << std::flush;
    }
    failing = true;
    return;
  }
  if (failing) {
    log << options.log_tag << " " << what << "s are written again (" << failures
        << " failed in all)\n"
        << std::flush;
  }
  failing = false;
}

// Every 10 s (a statvfs): the gauge, and one line when space runs low and
// one when it is back.
void LearnerLoop::Impl::check_free_disk() {
  if (disk_checked != Clock::time_point{} && seconds_since(disk_checked) < 10.0) return;
  disk_checked = Clock::now();
  std::error_code ec;
  const fs::space_info space = fs::space(options.run_dir, ec);
  if (ec) return;
  const auto free = static_cast<double>(space.available);
  series.free_bytes.set(free);
  const double low = options.low_disk_bytes;
  if (free < low && !disk_low) {
    log << options.log_tag << " " << options.run_dir << " has "
        << static_cast<std::int64_t>(free / (1024.0 * 1024.0))
        << " MiB free; training goes on when it fills, but snapshots, checkpoints and records "
           "are lost (counted) until space is freed\n"
        << std::flush;
  } else if (free >= 2.0 * low && disk_low) {
    log << options.log_tag << " " << options.run_dir << " has space again\n" << std::flush;
  }
  disk_low = free < (disk_low ? 2.0 : 1.0) * low;
}

void LearnerLoop::Impl::write_metrics() {
  check_free_disk();
  c.updates = ddpg.updates();
  series.env_steps.inc(static_cast<double>(c.env_steps - env_steps_reported));
  series.updates.inc(static_cast<double>(c.updates - updates_reported));
  series.received.inc(static_cast<double>(c.transitions - transitions_reported));
  series.episodes.inc(static_cast<double>(c.episodes - episodes_reported));
  series.diverged.inc(static_cast<double>(c.episodes_diverged - diverged_reported));
  env_steps_reported = c.env_steps;
  updates_reported = c.updates;
  transitions_reported = c.transitions;
  episodes_reported = c.episodes;
  diverged_reported = c.episodes_diverged;
  series.replay.set(static_cast<double>(replay.size()));
  series.critic.set(stats.critic_loss);
  series.actor_loss.set(stats.actor_loss);
  series.mean_q.set(stats.mean_q);
  series.success.set(success_rate());
  if (const double window = seconds_since(busy_window_start); window >= 2.0) {
    busy = std::min(1.0, update_seconds / window);
    series.busy.set(busy);
    update_seconds = 0.0;
    busy_window_start = Clock::now();
  }
  const std::uint64_t lost_before = jsonl.lines_lost();
  const bool wrote = jsonl.maybe_write();
  if (jsonl.lines_lost() > lost_before && !metrics_failing) {
    log << options.log_tag << " " << jsonl.last_error()
        << "; training goes on, metrics lines are lost (counted) until it can write again\n"
        << std::flush;
    metrics_failing = true;
  } else if (wrote && metrics_failing) {
    log << options.log_tag << " metrics.jsonl is written again (" << jsonl.lines_lost()
        << " lines lost in all)\n"
        << std::flush;
    metrics_failing = false;
  }
}

LearnerLoop::LearnerLoop(const TrainConfig& config, LearnerLoopOptions options,
                         const envs::ModelDescription& model, const envs::ObservationLayout& layout)
    : impl_(std::make_unique<Impl>(config, std::move(options), model, layout)) {
  impl_->on_publish = &on_publish;
  impl_->on_snapshot = &on_snapshot;
  const Impl& s = *impl_;
  impl_->env_steps_reported = s.c.env_steps;
  impl_->transitions_reported = s.c.transitions;
  impl_->episodes_reported = s.c.episodes;
  impl_->diverged_reported = s.c.episodes_diverged;
  impl_->updates_reported = s.c.updates;
  // Resumed totals appear in the counters at once (whole-run series).
  impl_->series.env_steps.inc(static_cast<double>(s.c.env_steps));
  impl_->series.received.inc(static_cast<double>(s.c.transitions));
  impl_->series.episodes.inc(static_cast<double>(s.c.episodes));
  impl_->series.diverged.inc(static_cast<double>(s.c.episodes_diverged));
  impl_->series.updates.inc(static_cast<double>(s.c.updates));
}

LearnerLoop::~LearnerLoop() = default;

void LearnerLoop::start() {
  impl_->check_state();  // the state to fall back on before the first good update
  impl_->publish();
}

bool LearnerLoop::can_insert() const { return impl_->limiter.can_insert(); }

void LearnerLoop::observe(const Eigen::Ref<const Eigen::MatrixXf>& observations) {
  if (impl_->config.learner.normalize_observations && observations.cols() > 0)
    impl_->ddpg.observe(observations);
}

void LearnerLoop::insert(const float* obs, const float* action, float reward, const float* next_obs,
                         float discount) {
  impl_->replay.add(obs, action, reward, next_obs, discount);
  ++impl_->c.transitions;
}

void LearnerLoop::add_env_steps(std::int64_t n) {
  if (n <= 0) return;
  // The limiter ties updates to env steps (updates_per_env_step), not to
  // transitions: hindsight copies ride along free.
  impl_->limiter.try_insert(n);
  impl_->c.env_steps += n;
}

void LearnerLoop::episode_end(EpisodeRecord record) {
  Impl& s = *impl_;
  ++s.c.episodes;
  s.c.episodes_diverged += record.diverged ? 1 : 0;
  s.recent_success.push_back(record.success);
  if (s.recent_success.size() > 100) s.recent_success.pop_front();
  record.env_steps = s.c.env_steps;
  record.wall_seconds = s.wall_now();
  s.episode_log.append(record);
}

void LearnerLoop::flush_episodes() {
  Impl& s = *impl_;
  const bool written = s.episode_log.flush();
  if (written == s.episodes_failing) {  // the state changed: say so once
    s.episodes_failing = !written;
    s.log << s.options.log_tag << " " << s.episode_log.path()
          << (written ? " is written again (" + std::to_string(s.episode_log.records_lost()) +
                            " episode records lost in all)"
                      : ": cannot write (disk full?); training goes on, episode records are "
                        "lost (counted) until it can write again")
          << "\n"
          << std::flush;
  }
}

void LearnerLoop::note_acting_version(std::uint64_t version) {
  const Impl::Published& p = impl_->published_at[version % Impl::kPublishedKept];
  if (p.version == version && p.version != 0)
    impl_->series.lag.set(static_cast<double>(impl_->ddpg.updates() - p.updates));
}

void LearnerLoop::Impl::undo(const std::string& why) {
  ++c.updates_undone;
  series.undone.inc();
  if (c.updates_undone == 1 || c.updates_undone % 1000 == 0) {
    log << options.log_tag << " " << why
        << ": undone, the learner state of <= 1 s before restored (" << c.updates_undone
        << " so far; freefloat_learner_updates_undone_total)\n"
        << std::flush;
  }
  // The update count, and so the rate limiter's and the metrics'
  // accounting, keeps going forward.
  last_good.updates = ddpg.updates();
  ddpg.restore_state(last_good);
  stats = {};
}

void LearnerLoop::Impl::check_state() {
  learner::DdpgState candidate = ddpg.save_state();
  if (const std::string part = first_non_finite(candidate); !part.empty()) {
    undo(part + " holds NaN or infinite values");
    return;
  }
  last_good = std::move(candidate);
  last_good_saved = Clock::now();
}

void LearnerLoop::Impl::update_once() {
  if (last_good.actor.empty()) check_state();  // the state to fall back on
  const auto update_start = Clock::now();
  stats = ddpg.update_from(replay);
  update_seconds += seconds_since(update_start);
  // A poisoned batch (or a diverging critic): non-finite losses at once, or
  // overflowing optimiser moments that freeze the weights without a NaN
  // loss, found by the state check at most a second later.
  if (!std::isfinite(stats.critic_loss) || !std::isfinite(stats.actor_loss) ||
      !std::isfinite(stats.mean_q)) {
    std::ostringstream why;
    why << "an update's loss was not finite (critic " << stats.critic_loss << ", actor "
        << stats.actor_loss << ")";
    undo(why.str());
  } else if (seconds_since(last_good_saved) >= 1.0) {
    check_state();
  }
}

int LearnerLoop::run_updates(std::chrono::duration<double> budget) {
  Impl& s = *impl_;
  const auto round_start = Clock::now();
  int done = 0;
  while (Clock::now() - round_start < budget && s.limiter.try_update()) {
    s.update_once();
    ++done;
    if (s.ddpg.updates() - s.last_publish_updates >= s.options.publish_every_updates) s.publish();
  }
  s.c.updates = s.ddpg.updates();
  return done;
}

void LearnerLoop::tick() {
  Impl& s = *impl_;
  if (s.next_snapshot > 0 && s.c.env_steps >= s.next_snapshot) {
    s.write_periodic("snapshot", s.c.snapshot_write_failures, s.series.snapshot_failures,
                     s.snapshots_failing, [&s] { s.snapshot(); });
    while (s.next_snapshot <= s.c.env_steps) s.next_snapshot += s.config.evaluation.every_env_steps;
  }
  if (s.config.checkpoint.every_seconds > 0 &&
      seconds_since(s.last_checkpoint) >= s.config.checkpoint.every_seconds) {
    s.write_periodic("checkpoint", s.c.checkpoint_write_failures, s.series.checkpoint_failures,
                     s.checkpoints_failing, [&s] { s.checkpoint(); });
    s.last_checkpoint = Clock::now();  // a failed one too: the next try is an interval away
  }
  s.write_metrics();
}

BestUpdate LearnerLoop::record_evaluation(const policy::PolicySnapshot& snapshot,
                                          const evaluator::EvalSummary& eval) {
  Impl& s = *impl_;
  const std::uint64_t version = snapshot.metadata.policy_version;
  write_evaluation(s.options.run_dir, version, eval);
  const BestUpdate best = update_best_snapshot(s.options.run_dir, snapshot, eval);
  // One write of the whole line: the loop's own metrics lines go to the same file.
  const std::string line =
      evaluation_jsonl(version, static_cast<std::int64_t>(snapshot.metadata.env_steps),
                       static_cast<std::int64_t>(snapshot.metadata.training_step), s.wall_now(),
                       eval) +
      "\n";
  const std::string path = (fs::path(s.options.run_dir) / "metrics.jsonl").string();
  std::ofstream out(path, std::ios::app | std::ios::binary);
  out.write(line.data(), static_cast<std::streamsize>(line.size()));
  out.flush();
  if (!out) {
    s.log << s.options.log_tag << " the evaluation line of policy " << version << " was not "
          << "written to " << path << " (eval/policy-" << version << ".json has it)\n"
          << std::flush;
  }
  return best;
}

bool LearnerLoop::budget_reached() const {
  const Impl& s = *impl_;
  if (s.max_env_steps > 0 && s.c.env_steps >= s.max_env_steps) return true;
  return s.max_minutes > 0 && s.wall_now() >= 60.0 * s.max_minutes;
}

LearnerLoopSummary LearnerLoop::finish(bool stopped_early,
                                       const std::function<std::string()>& extra_summary) {
  Impl& s = *impl_;
  s.limiter.close();
  s.snapshot();
  s.checkpoint();
  flush_episodes();
  s.write_metrics();
  s.jsonl.write();
  LearnerLoopSummary out;
  out.counters = counters();
  out.final_snapshot = s.last_snapshot_path;
  out.final_checkpoint = s.last_checkpoint_path;
  out.wall_seconds = seconds_since(s.started);
  out.stopped_early = stopped_early;
  nlohmann::json j = {{"run_dir", s.options.run_dir},
                      {"env_steps", s.c.env_steps},
                      {"transitions", s.c.transitions},
                      {"updates", s.c.updates},
                      {"episodes", s.c.episodes},
                      {"episodes_diverged", s.c.episodes_diverged},
                      {"wall_s", out.wall_seconds},
                      {"wall_s_total", s.wall_now()},
                      {"resumes", s.c.resumes},
                      {"updates_undone", s.c.updates_undone},
                      {"snapshot_write_failures", s.c.snapshot_write_failures},
                      {"checkpoint_write_failures", s.c.checkpoint_write_failures},
                      {"final_checkpoint", s.last_checkpoint_path},
                      {"stopped_early", stopped_early},
                      {"final_policy_version", s.c.weights_version},
                      {"final_snapshot", s.last_snapshot_path}};
  if (extra_summary) j.update(nlohmann::json::parse(extra_summary()));
  common::write_file_atomically((fs::path(s.options.run_dir) / "summary.json").string(),
                                j.dump(2) + "\n");
  return out;
}

LearnerLoopCounters LearnerLoop::counters() const {
  LearnerLoopCounters k = impl_->c;
  k.updates = impl_->ddpg.updates();
  k.wall_seconds = impl_->wall_now();
  return k;
}
double LearnerLoop::recent_success_rate() const { return impl_->success_rate(); }
double LearnerLoop::busy_ratio() const { return impl_->busy; }
const learner::UpdateStats& LearnerLoop::last_update() const { return impl_->stats; }
const learner::ReplayBuffer& LearnerLoop::replay() const { return impl_->replay; }
learner::Ddpg& LearnerLoop::ddpg() { return impl_->ddpg; }
const learner::Ddpg& LearnerLoop::ddpg() const { return impl_->ddpg; }
const std::string& LearnerLoop::run_id() const { return impl_->run_id; }
const TrainConfig& LearnerLoop::config() const { return impl_->config; }
metrics::MetricsRegistry& LearnerLoop::metrics() { return impl_->registry; }
std::uint32_t LearnerLoop::resumes() const { return impl_->c.resumes; }
const std::string& LearnerLoop::resumed_from() const { return impl_->resumed_path; }
double LearnerLoop::wall_seconds() const { return impl_->wall_now(); }

}  // namespace freefloat::training
