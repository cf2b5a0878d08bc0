// Multi-process tests of the cluster services on loopback (issue 4,
// "Reliability" and "Bad input"): real `freefloat learner|actor|train`
// processes, bounded in time.
#include "freefloat/services/cluster.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/learner/ddpg.hpp"
#include "freefloat/services/client.hpp"
#include "freefloat/training/checkpoint.hpp"
#include "freefloat/training/run_files.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/curve.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../actors/featherweight_model.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using freefloat::services::query_status;

namespace {

// Small and fast: 3-DOF fixed-base reach, tiny networks, tiny suites.
constexpr const char* kTinyConfig = R"(scenario: reach3-fixed-base
seed: 7
envs: 2
max_env_steps: 0
learning_starts: 256
random_steps: 256
updates_per_env_step: 0.25
report_seconds: 0.5
learner:
  hidden: [16, 16]
  batch_size: 32
evaluation:
  every_env_steps: 1500
  episodes: 2
  seed: 1000
checkpoint:
  every_seconds: 0.5
  keep: 2
)";

class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    path_ = fs::temp_directory_path() /
            ("freefloat-services-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// A child `freefloat` process, killed (SIGKILL) if still running at the end.
class Process {
 public:
  Process(std::vector<std::string> args, const fs::path& log) {
    args.insert(args.begin(), FREEFLOAT_BINARY);
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
  }
  ~Process() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  void kill(int sig) { ::kill(pid_, sig); }
  // Exit status after waiting up to `timeout`; -1 on timeout.
  int wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(20ms);
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path write_config(const fs::path& dir) {
  const fs::path p = dir / "tiny.yaml";
  std::ofstream(p) << kTinyConfig;
  return p;
}

freefloat::services::LearnerEndpoints wait_for_endpoints(const fs::path& run_dir) {
  for (int i = 0; i < 600 && !fs::exists(run_dir / "endpoints.json"); ++i)
    std::this_thread::sleep_for(50ms);
  return freefloat::services::read_endpoints(run_dir.string());
}

std::vector<std::string> learner_args(const fs::path& config, const fs::path& run_dir) {
  return {"learner",
          "--config",
          config.string(),
          "--run-dir",
          run_dir.string(),
          "--ingest",
          "tcp://127.0.0.1:*",
          "--broadcast",
          "tcp://127.0.0.1:*",
          "--requests",
          "tcp://127.0.0.1:*",
          "--publish-every",
          "20"};
}

std::vector<std::string> actor_args(const freefloat::services::LearnerEndpoints& ep, int id) {
  return {"actor",
          "--ingest",
          ep.addresses.ingest,
          "--broadcast",
          ep.addresses.broadcast,
          "--requests",
          ep.addresses.requests,
          "--id",
          std::to_string(id),
          "--envs",
          "2",
          "--batch",
          "32"};
}

const freefloat::proto::ActorStatus* find_actor(const freefloat::proto::StatusReply& s,
                                                std::uint32_t id) {
  for (const auto& a : s.actors())
    if (a.actor_id() == id) return &a;
  return nullptr;
}

// Polls status until `pred` holds or `timeout` passes.
template <class Pred>
freefloat::proto::StatusReply wait_status(const std::string& requests, Pred pred,
                                          std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  freefloat::proto::StatusReply s;
  while (std::chrono::steady_clock::now() < deadline) {
    s = query_status(requests);
    if (pred(s)) return s;
    std::this_thread::sleep_for(100ms);
  }
  return s;
}

}  // namespace

TEST(LocalCluster, TwoActorRunProducesSnapshotsEvaluationsAndDataFromBoth) {
  // 8000 steps, not 3000: on a loaded host one actor's join can take a second
  // (REQ timeout, back-off) while the other alone finished 3000 steps.
  TempDir dir("train");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  const std::string cmd = std::string("timeout 240 ") + FREEFLOAT_BINARY + " train --config " +
                          config.string() + " --actors 2 --envs 2 --max-env-steps 8000 --run-dir " +
                          run.string() + " > " + (dir.path() / "train.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(dir.path() / "train.log");
  EXPECT_TRUE(fs::exists(run / "snapshots" / "latest"));
  EXPECT_TRUE(fs::exists(run / "config.yaml"));
  int evals = 0;
  for (const auto& e : fs::directory_iterator(run / "eval")) {
    const auto j = nlohmann::json::parse(read_text(e.path()));
    EXPECT_EQ(j.at("episodes").get<int>(), 2);
    ++evals;
  }
  EXPECT_GE(evals, 1) << read_text(run / "logs" / "evaluator.log");
  const auto summary = nlohmann::json::parse(read_text(run / "summary.json"));
  EXPECT_GE(summary.at("env_steps").get<std::int64_t>(), 8000);
  EXPECT_GT(summary.at("updates").get<std::int64_t>(), 0);
  // Both actors delivered transitions (the learner's per-actor counters).
  std::string last;
  std::ifstream metrics(run / "metrics.jsonl");
  for (std::string line; std::getline(metrics, line);)
    if (line.find("freefloat_learner_actor_transitions_total") != std::string::npos) last = line;
  ASSERT_FALSE(last.empty());
  const auto j = nlohmann::json::parse(last);
  EXPECT_GT(j.value("freefloat_learner_actor_transitions_total{actor=\"0\"}", 0.0), 0.0);
  EXPECT_GT(j.value("freefloat_learner_actor_transitions_total{actor=\"1\"}", 0.0), 0.0);
  // Prometheus conventions: counters end in _total, gauges do not.
  EXPECT_GE(j.value("freefloat_learner_env_steps_total", 0.0), 8000.0);
  EXPECT_GT(j.value("freefloat_learner_updates_total", 0.0), 0.0);
  EXPECT_FALSE(j.contains("freefloat_learner_updates"));

  // One episodes.jsonl line per finished actor episode, with the report's keys.
  std::ifstream episodes(run / "episodes.jsonl");
  int lines = 0;
  std::set<int> actors_seen;
  std::int64_t last_steps = 0;
  for (std::string line; std::getline(episodes, line); ++lines) {
    const auto e = nlohmann::json::parse(line);
    for (const char* key :
         {"env_steps", "actor", "return", "length", "success", "capture_avoid", "wall_seconds"})
      ASSERT_TRUE(e.contains(key)) << key << " missing in " << line;
    EXPECT_EQ(e.at("length").get<int>(), 400) << line;  // spec §3: 400-step episodes
    EXPECT_GE(e.at("env_steps").get<std::int64_t>(), last_steps);
    last_steps = e.at("env_steps").get<std::int64_t>();
    actors_seen.insert(e.at("actor").get<int>());
  }
  EXPECT_EQ(lines, summary.at("episodes").get<int>());
  EXPECT_GE(lines, 2);  // 8000 steps of 4 envs: about five 400-step episodes each
  EXPECT_FALSE(actors_seen.empty());
  for (int a : actors_seen) EXPECT_TRUE(a == 0 || a == 1) << a;
  // The final counts come from summary.json, and Ctrl-C or the budget leave a checkpoint.
  const std::string out = read_text(dir.path() / "train.log");
  EXPECT_NE(out.find("counts from:     " + (run / "summary.json").string()), std::string::npos)
      << out;
  EXPECT_NE(out.find("env steps:       " + std::to_string(summary.at("env_steps").get<int>())),
            std::string::npos)
      << out;
  EXPECT_FALSE(freefloat::training::list_checkpoints(run.string()).empty());
  // The config's random_steps (256) is the fleet's total: each of 2 does
  // half of what is left when it joins. The first to join sees all 256 left
  // (nothing is sent before a join); a late joiner may see less.
  int full_shares = 0;
  for (const char* name : {"actor-0.log", "actor-1.log"}) {
    const std::string actor_log = read_text(run / "logs" / name);
    const auto at = actor_log.find("random warm-up ");
    ASSERT_NE(at, std::string::npos) << actor_log;
    const int share = std::stoi(actor_log.substr(at + 15));
    EXPECT_LE(share, 128) << actor_log;
    if (actor_log.find("random warm-up 128 env steps (1/2 of the 256 the run has left)") !=
        std::string::npos)
      ++full_shares;
  }
  EXPECT_GE(full_shares, 1);
}

TEST(LearnerService, KilledActorDoesNotStopTrainingAndARestartedOneRejoins) {
  TempDir dir("kill");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process a0(actor_args(ep, 0), dir.path() / "a0.log");
  auto a1 = std::make_unique<Process>(actor_args(ep, 1), dir.path() / "a1.log");
  auto s = wait_status(
      ep.addresses.requests,
      [](const auto& st) { return st.actors_size() == 2 && st.updates() > 50; }, 60s);
  ASSERT_EQ(s.actors_size(), 2) << read_text(dir.path() / "learner.log");
  a1->kill(SIGKILL);
  a1->wait(5s);
  const auto updates_at_kill = s.updates();
  s = wait_status(
      ep.addresses.requests, [&](const auto& st) { return st.updates() > updates_at_kill + 50; },
      60s);
  EXPECT_GT(s.updates(), updates_at_kill + 50) << "learner stopped training after kill -9";
  // Restart: it joins and sends again, with the current weights, within a
  // second of starting (issue 4), measured from the spawn to its join line.
  const std::uint64_t version_before = query_status(ep.addresses.requests).weights_version();
  const auto restart = std::chrono::steady_clock::now();
  a1 = std::make_unique<Process>(actor_args(ep, 1), dir.path() / "a1b.log");
  std::string log;
  while (std::chrono::steady_clock::now() - restart < 30s &&
         (log = read_text(dir.path() / "a1b.log")).find("joined run") == std::string::npos)
    std::this_thread::sleep_for(5ms);
  const double join_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - restart).count();
#if defined(__SANITIZE_ADDRESS__)
  constexpr double kJoinLimit = 5.0;  // ASan+UBSan build (CI step 1): everything is ~3x slower
#else
  constexpr double kJoinLimit = 1.0;
#endif
  EXPECT_LT(join_s, kJoinLimit) << log;
  const auto at = log.find("with weights version ");
  ASSERT_NE(at, std::string::npos) << log;
  const std::uint64_t joined_version = std::stoull(log.substr(at + 21));
  EXPECT_GE(joined_version, version_before)
      << "restarted actor got older weights than the learner's current ones: " << log;
  EXPECT_GT(joined_version, 1u) << log;
  // Frames the killed actor left in the learner's socket queue still arrive,
  // so compare with the count at the new process's join.
  s = query_status(ep.addresses.requests);
  const std::uint64_t sent_at_join = find_actor(s, 1)->transitions();
  s = wait_status(
      ep.addresses.requests,
      [&](const auto& st) {
        const auto* a = find_actor(st, 1);
        return a && a->transitions() > sent_at_join;
      },
      30s);
  const auto* a = find_actor(s, 1);
  ASSERT_NE(a, nullptr);
  EXPECT_GT(a->transitions(), sent_at_join);
  EXPECT_LT(a->last_seen_seconds_ago(), 1.0);
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
  EXPECT_TRUE(fs::exists(run / "summary.json"));
}

// A learner that may ingest only a trickle (8 updates per env step of a
// (256, 256) network) holds its actor back: the actor waits instead of
// stepping on, so it is never more than its bounded queue plus the few
// frames libzmq holds ahead of the learner's env-step count, and it drops
// nothing. (Before session 3 the actor ran ahead by thousands of frames.)
TEST(LearnerService, ARateLimitedLearnerHoldsItsActorsBack) {
  TempDir dir("backpressure");
  const fs::path config = dir.path() / "slow.yaml";
  std::ofstream(config) << R"(scenario: reach3-fixed-base
seed: 7
envs: 2
max_env_steps: 0
learning_starts: 64
random_steps: 64
updates_per_env_step: 8
report_seconds: 0.5
learner:
  hidden: [256, 256]
  batch_size: 64
evaluation:
  every_env_steps: 0
  episodes: 1
)";
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process actor(actor_args(ep, 0), dir.path() / "a0.log");
  wait_status(
      ep.addresses.requests, [](const auto& st) { return st.updates() > 200; }, 60s);
  // Long enough that an actor without backpressure would be far past the
  // bound (it steps ~2 000 env steps/s here).
  std::this_thread::sleep_for(6s);
  actor.kill(SIGTERM);
  ASSERT_EQ(actor.wait(30s), 0) << read_text(dir.path() / "a0.log");
  const std::string log = read_text(dir.path() / "a0.log");
  const auto at = log.find("stopped: ");
  ASSERT_NE(at, std::string::npos) << log;
  const std::int64_t actor_steps = std::stoll(log.substr(at + 9));
  EXPECT_NE(log.find(" 0 dropped"), std::string::npos) << log;
  const auto waits_at = log.find(" backpressure waits", at);
  ASSERT_NE(waits_at, std::string::npos) << log;
  const auto waits_from = log.rfind(' ', waits_at - 1) + 1;
  EXPECT_GT(std::stoll(log.substr(waits_from, waits_at - waits_from)), 0) << log;
  const auto s = query_status(ep.addresses.requests);
  // Queue (64 frames) + libzmq (4 at the actor, 8 at the learner) + the
  // batch being filled, 32 transitions = 32 env steps each; plus what the
  // kernel buffers hold (SO_SNDBUF + SO_RCVBUF of 256 KiB, doubled by
  // Linux) at >= 4 * (2 * 37 + 3 + 2) bytes per transition; 25 % slack.
  const std::int64_t frames = (64 + 4 + 8 + 2) * 32;
  const std::int64_t kernel = (4 * 256 * 1024) / (4 * (2 * 37 + 3 + 2));
  const std::int64_t bound = (frames + kernel) * 5 / 4;
  EXPECT_LE(actor_steps - static_cast<std::int64_t>(s.env_steps()), bound)
      << "actor " << actor_steps << " env steps, learner " << s.env_steps();
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
}

TEST(LearnerService, HostileIngestFramesAreRejectedByReasonWhileValidTrafficContinues) {
  TempDir dir("hostile");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process actor(actor_args(ep, 0), dir.path() / "a0.log");
  auto s = wait_status(
      ep.addresses.requests, [](const auto& st) { return st.transitions_received() > 0; }, 60s);
  ASSERT_GT(s.transitions_received(), 0u) << read_text(dir.path() / "learner.log");

  // A valid frame from this run to mutate (the run id and hash from the reply
  // header are what the learner expects).
  freefloat::transport::Context ctx;
  // Hostile in ways that need neither the run's hash nor its dims: random
  // bytes, truncations, bit flips, and intact frames of another run.
  freefloat::proto::Header header = freefloat::transport::make_header("another-run", 1);
  freefloat::transport::TransitionBatchBuilder builder(header, 99, 10, 3, 4);
  std::vector<float> o(10, 0.5f), act(3, 0.1f);
  for (int i = 0; i < 4; ++i) builder.add(o, act, 1.0f, o, false, false, 0.99f);
  std::string valid;
  builder.finish(valid);

  freefloat::transport::PushSender push(ctx, ep.addresses.ingest);
  std::mt19937 gen(5);
  constexpr int kHostile = 100000;
  std::string frame;
  int sent = 0;
  for (int i = 0; i < kHostile; ++i) {
    switch (i % 4) {
      case 0:  // random bytes
        frame.assign(1 + gen() % 64, '\0');
        for (auto& c : frame) c = static_cast<char>(gen());
        break;
      case 1:  // truncated
        frame = valid.substr(0, gen() % valid.size());
        break;
      case 2:  // bit flip
        frame = valid;
        frame[gen() % frame.size()] ^= static_cast<char>(1u << (gen() % 8));
        break;
      default:  // intact but another run / wrong shape
        frame = valid;
        break;
    }
    if (push.send(frame, 2000ms) == freefloat::transport::SendResult::kSent) ++sent;
  }
  ASSERT_EQ(sent, kHostile);
  const auto before = s.transitions_received();
  s = wait_status(
      ep.addresses.requests,
      [&](const auto& st) {
        return st.transitions_rejected() >= static_cast<std::uint64_t>(kHostile) &&
               st.transitions_received() > before + 500;
      },
      120s);
  EXPECT_EQ(s.transitions_rejected(), static_cast<std::uint64_t>(kHostile));
  EXPECT_GT(s.transitions_received(), before + 500) << "valid traffic stopped";
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
  // Counted by reason in metrics.jsonl; logged once per cause.
  std::string last;
  std::ifstream metrics(run / "metrics.jsonl");
  for (std::string line; std::getline(metrics, line);) last = line;
  const auto j = nlohmann::json::parse(last);
  const double malformed =
      j.value("freefloat_learner_frames_rejected_total{reason=\"malformed\"}", 0.0);
  const double run_id_rejects =
      j.value("freefloat_learner_frames_rejected_total{reason=\"run_id\"}", 0.0);
  EXPECT_GT(malformed, 0.5 * kHostile);
  EXPECT_GE(run_id_rejects, kHostile / 4);
  const std::string log = read_text(dir.path() / "learner.log");
  std::size_t lines = 0;
  for (std::size_t p = log.find("refused an ingest frame"); p != std::string::npos;
       p = log.find("refused an ingest frame", p + 1))
    ++lines;
  EXPECT_LE(lines, freefloat::transport::kRejectReasonCount) << log;
  EXPECT_GE(lines, 2u);
}

namespace {

// The newest checkpoint's counters (what a resume must continue from).
freefloat::training::CheckpointCounters newest_checkpoint(const fs::path& run,
                                                          std::int64_t* updates) {
  const auto files = freefloat::training::list_checkpoints(run.string());
  if (files.empty()) return {};
  const auto c = freefloat::training::read_checkpoint(files.back());
  if (updates) *updates = c.learner.updates;
  return c.counters;
}

std::string metrics_value_line(const fs::path& run) {
  std::string last;
  std::ifstream metrics(run / "metrics.jsonl");
  for (std::string line; std::getline(metrics, line);)
    if (line.find("freefloat_learner_env_steps_total") != std::string::npos) last = line;
  return last;
}

}  // namespace

TEST(LearnerService, KilledLearnerResumesFromItsCheckpointAndActorsReconnectOnTheirOwn) {
  TempDir dir("resume");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  auto learner = std::make_unique<Process>(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process actor(actor_args(ep, 0), dir.path() / "a0.log");
  const auto s0 = wait_status(
      ep.addresses.requests, [](const auto& st) { return st.updates() > 200; }, 90s);
  ASSERT_GT(s0.updates(), 200u) << read_text(dir.path() / "learner.log");
  // Let a periodic checkpoint (every 0.5 s) land after some training.
  std::int64_t ckpt_updates = 0;
  for (int i = 0; i < 200 && ckpt_updates < 100; ++i) {
    std::this_thread::sleep_for(50ms);
    newest_checkpoint(run, &ckpt_updates);
  }
  ASSERT_GE(ckpt_updates, 100) << "no periodic checkpoint after 100 updates";
  learner->kill(SIGKILL);
  learner->wait(5s);
  std::int64_t u = 0;
  const auto k = newest_checkpoint(run, &u);
  ASSERT_GT(u, 0);

  // Resume: its own config, the same ports (the actor keeps its addresses).
  learner = std::make_unique<Process>(
      std::vector<std::string>{"learner", "--resume", "--run-dir", run.string(), "--ingest",
                               "tcp://127.0.0.1:*", "--broadcast", "tcp://127.0.0.1:*",
                               "--requests", "tcp://127.0.0.1:*", "--publish-every", "20"},
      dir.path() / "learner2.log");
  std::this_thread::sleep_for(200ms);
  freefloat::proto::StatusReply s;
  for (int i = 0; i < 100; ++i) {
    try {
      s = query_status(ep.addresses.requests);
      if (s.resumes() == 1) break;
    } catch (const std::exception&) {
    }
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(s.resumes(), 1u) << read_text(dir.path() / "learner2.log");
  EXPECT_EQ(freefloat::services::read_endpoints(run.string()).addresses.requests,
            ep.addresses.requests);
  // Counters continue from the checkpoint, not from zero.
  EXPECT_GE(s.updates(), static_cast<std::uint64_t>(u));
  EXPECT_GE(s.env_steps(), static_cast<std::uint64_t>(k.env_steps));
  EXPECT_GT(s.weights_version(), k.weights_version);
  // The same actor process (never restarted) reconnects and delivers again,
  // and the learner trains on (replay is not checkpointed: a fresh warm-up).
  s = wait_status(
      ep.addresses.requests,
      [&](const auto& st) {
        const auto* a = find_actor(st, 0);
        return a && a->transitions() > 0 && st.updates() > static_cast<std::uint64_t>(u) + 50;
      },
      90s);
  const auto* a = find_actor(s, 0);
  ASSERT_NE(a, nullptr) << "the actor did not reconnect: " << read_text(dir.path() / "a0.log");
  EXPECT_GT(s.updates(), static_cast<std::uint64_t>(u) + 50);
  EXPECT_EQ(actor.wait(0ms), -1) << "the actor exited";
  // It follows the resumed learner's weights although their version may be
  // below one the killed learner broadcast after its checkpoint.
  for (int i = 0;
       i < 100 && read_text(dir.path() / "a0.log").find("learner restarted") == std::string::npos;
       ++i)
    std::this_thread::sleep_for(100ms);
  EXPECT_NE(read_text(dir.path() / "a0.log").find("learner restarted"), std::string::npos)
      << read_text(dir.path() / "a0.log");
  EXPECT_NE(read_text(dir.path() / "learner2.log").find("resumed from"), std::string::npos);

  // A clean stop writes a final checkpoint with the counters of the end.
  learner->kill(SIGTERM);
  EXPECT_EQ(learner->wait(60s), 0);
  const auto summary = nlohmann::json::parse(read_text(run / "summary.json"));
  EXPECT_EQ(summary.at("resumes").get<int>(), 1);
  std::int64_t final_updates = 0;
  newest_checkpoint(run, &final_updates);
  EXPECT_EQ(final_updates, summary.at("updates").get<std::int64_t>());

  // Resuming with another config is refused, naming both.
  const fs::path other = dir.path() / "other.yaml";
  std::ofstream(other) << std::string(kTinyConfig) << "max_minutes: 5\n";
  Process bad({"learner", "--resume", "--config", other.string(), "--run-dir", run.string()},
              dir.path() / "bad.log");
  EXPECT_EQ(bad.wait(60s), 1);
  EXPECT_NE(read_text(dir.path() / "bad.log").find("differs from the run's own"), std::string::npos)
      << read_text(dir.path() / "bad.log");
}

TEST(LearnerService, CurveAdmitsOnlyListedActorKeys) {
  if (!freefloat::transport::curve_available()) GTEST_SKIP() << "libzmq without CURVE";
  TempDir dir("curve");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  const fs::path keys = dir.path() / "keys";
  using freefloat::transport::generate_keypair;
  using freefloat::transport::write_keypair;
  const auto learner_keys = generate_keypair();
  const auto listed = generate_keypair();
  const auto tool = generate_keypair();
  write_keypair(learner_keys, keys.string(), "learner");
  write_keypair(listed, keys.string(), "listed");
  write_keypair(generate_keypair(), keys.string(), "unlisted");
  const fs::path allow = dir.path() / "authorized.txt";
  std::ofstream(allow) << "# admitted actors\n"
                       << listed.public_key << "\n"
                       << tool.public_key << "\n";

  auto args = learner_args(config, run);
  args.insert(args.end(), {"--curve-server-key", (keys / "learner.secret").string(),
                           "--curve-authorized", allow.string()});
  Process learner(args, dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  const auto curve_actor = [&](int id, const std::string& name) {
    auto a = actor_args(ep, id);
    a.insert(a.end(), {"--curve-client-key", (keys / (name + ".secret")).string(),
                       "--curve-server-key", (keys / "learner.public").string()});
    return a;
  };
  Process good(curve_actor(0, "listed"), dir.path() / "good.log");
  Process bad(curve_actor(1, "unlisted"), dir.path() / "bad.log");
  // An actor without keys at all is refused too.
  Process plain(actor_args(ep, 2), dir.path() / "plain.log");

  freefloat::transport::SocketOptions tool_socket;
  tool_socket.curve_client = freefloat::transport::CurveClientKeys{tool, learner_keys.public_key};
  freefloat::proto::StatusReply s;
  const auto deadline = std::chrono::steady_clock::now() + 90s;
  while (std::chrono::steady_clock::now() < deadline) {
    s = query_status(ep.addresses.requests, 1000ms, tool_socket);
    const auto* g = find_actor(s, 0);
    if (g && g->transitions() > 2000) break;
    std::this_thread::sleep_for(100ms);
  }
  const auto* g = find_actor(s, 0);
  ASSERT_NE(g, nullptr) << read_text(dir.path() / "good.log")
                        << read_text(dir.path() / "learner.log");
  EXPECT_GT(g->transitions(), 2000u);
  // The unlisted ones: no weights (never joined), no transitions delivered.
  EXPECT_EQ(find_actor(s, 1), nullptr);
  EXPECT_EQ(find_actor(s, 2), nullptr);
  EXPECT_EQ(read_text(dir.path() / "bad.log").find("joined run"), std::string::npos)
      << read_text(dir.path() / "bad.log");
  EXPECT_EQ(read_text(dir.path() / "plain.log").find("joined run"), std::string::npos);
  EXPECT_NE(read_text(dir.path() / "good.log").find("joined run"), std::string::npos);
  // A tool without an admitted key gets no status either.
  EXPECT_THROW(query_status(ep.addresses.requests, 300ms), std::runtime_error);
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
  const auto j = nlohmann::json::parse(metrics_value_line(run));
  EXPECT_GT(j.value("freefloat_learner_curve_denied_total", 0.0), 0.0);
}

TEST(LearnerService, WithoutKeysOrAllowRemoteItBindsOnlyLoopback) {
  TempDir dir("loopback");
  const fs::path config = write_config(dir.path());
  Process learner({"learner", "--config", config.string(), "--run-dir",
                   (dir.path() / "run").string(), "--ingest", "tcp://0.0.0.0:*"},
                  dir.path() / "learner.log");
  EXPECT_EQ(learner.wait(60s), 1);
  const std::string log = read_text(dir.path() / "learner.log");
  EXPECT_NE(log.find("--allow-remote"), std::string::npos) << log;
  // Half a CURVE configuration is an error, not a silently open learner.
  Process half({"learner", "--config", config.string(), "--run-dir", (dir.path() / "run2").string(),
                "--curve-authorized", config.string()},
               dir.path() / "half.log");
  EXPECT_EQ(half.wait(60s), 1);
  EXPECT_NE(read_text(dir.path() / "half.log").find("--curve-server-key"), std::string::npos);
}

TEST(LearnerService, NewestEvaluationAppearsInTheLearnersMetrics) {
  TempDir dir("evalmetrics");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  // What the evaluator writes (training::write_evaluation), for two snapshots.
  std::ofstream(run / "eval" / "policy-3.json")
      << R"({"episodes":4,"success_rate":0.25,"capture_avoid_rate":0.25,"min_d_mean":0.3,)"
      << R"("min_theta_deg_mean":20.0})";
  std::ofstream(run / "eval" / "policy-12.json")
      << R"({"episodes":4,"success_rate":0.75,"capture_avoid_rate":0.5,"min_d_mean":0.05,)"
      << R"("min_theta_deg_mean":4.5})";
  const auto s = wait_status(
      ep.addresses.requests, [](const auto& st) { return st.eval_policy_version() == 12; }, 30s);
  EXPECT_EQ(s.eval_policy_version(), 12u);
  EXPECT_DOUBLE_EQ(s.eval_success_rate(), 0.75);
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
  const auto j = nlohmann::json::parse(metrics_value_line(run));
  EXPECT_DOUBLE_EQ(j.value("freefloat_eval_policy_version", 0.0), 12.0);
  EXPECT_DOUBLE_EQ(j.value("freefloat_eval_success_ratio", 0.0), 0.75);
  EXPECT_DOUBLE_EQ(j.value("freefloat_eval_capture_avoid_ratio", 0.0), 0.5);
  EXPECT_DOUBLE_EQ(j.value("freefloat_eval_min_distance_meters", 0.0), 0.05);
  EXPECT_DOUBLE_EQ(j.value("freefloat_eval_min_orientation_degrees", 0.0), 4.5);
}

TEST(BenchCluster, PrintsOneJsonLinePerActorCount) {
  TempDir dir("bench");
  const fs::path config = write_config(dir.path());
  const std::string cmd =
      std::string("timeout 120 ") + FREEFLOAT_BINARY + " bench cluster --config " +
      config.string() + " --actors 1 2 --envs 2 --seconds 1 --warmup 0.2 --work-dir " +
      (dir.path() / "work").string() + " > " + (dir.path() / "bench.out").string() + " 2> " +
      (dir.path() / "bench.err").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(dir.path() / "bench.err");
  std::ifstream out(dir.path() / "bench.out");
  std::vector<nlohmann::json> lines;
  for (std::string line; std::getline(out, line);) lines.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(lines.size(), 2u);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    EXPECT_EQ(lines[i].at("bench"), "cluster");
    EXPECT_EQ(lines[i].at("actors").get<int>(), static_cast<int>(i) + 1);
    EXPECT_EQ(lines[i].at("envs_per_actor").get<int>(), 2);
    EXPECT_GT(lines[i].at("env_steps_per_s").get<double>(), 0.0);
    EXPECT_FALSE(lines[i].at("learn").get<bool>());
  }
}

// n-step returns (issue 4): the actor sends each transition's bootstrap
// discount, so the short tails an episode end flushes carry gamma^m (m < n),
// not gamma^n. This test plays the learner itself to see the frames.
TEST(ActorService, SendsTheNStepDiscountOfEachTransitionIncludingShortTails) {
  namespace svc = freefloat::services;
  namespace tr = freefloat::transport;
  TempDir dir("nstep");
  freefloat::training::TrainConfig config = freefloat::training::parse_train_config(
      std::string(kTinyConfig) + "scenario_overrides: {episode_steps: 7}\n", "nstep.yaml");
  config.learner.n_step = 3;
  freefloat::training::resolve_scenario(config);
  config = freefloat::training::parse_train_config(freefloat::training::to_yaml(config), "again");
  ASSERT_EQ(config.collector.n_step, 3);
  const std::uint64_t hash = svc::wire_config_hash(config);
  const freefloat::envs::Env env(config.scenario);
  freefloat::learner::Ddpg ddpg(env.observation_size(), env.action_size(), config.learner);
  freefloat::proto::PolicyWeights weights;
  *weights.mutable_header() = tr::make_header("nstep", hash);
  weights.set_version(1);
  weights.set_learner_instance(1);
  *weights.mutable_policy() = svc::to_wire(freefloat::training::build_snapshot(
      ddpg, env.model(), env.observation_layout(), config, {.version = 1, .run_id = "nstep"}));

  tr::Context ctx;
  tr::PullReceiver ingest(ctx, "tcp://127.0.0.1:*");
  tr::Publisher pub(ctx, "tcp://127.0.0.1:*");
  tr::ReplyServer rep(ctx, "tcp://127.0.0.1:*");
  Process actor({"actor", "--ingest", ingest.endpoint(), "--broadcast", pub.endpoint(),
                 "--requests", rep.endpoint(), "--id", "0", "--envs", "1", "--batch", "16"},
                dir.path() / "actor.log");
  const auto answer_join = [&](std::string_view, std::string& out) {
    freefloat::proto::Reply reply;
    *reply.mutable_header() = tr::make_header("nstep", hash);
    auto* j = reply.mutable_join();
    *j->mutable_weights() = weights;
    j->set_run_id("nstep");
    j->set_config_yaml(freefloat::training::to_yaml(config));
    j->set_config_hash(hash);
    j->set_run_seed(config.seed);
    tr::encode(reply, out);
  };
  tr::TransitionDecoder decoder({.run_id = "nstep",
                                 .config_hash = hash,
                                 .obs_dim = static_cast<std::uint32_t>(env.observation_size()),
                                 .act_dim = static_cast<std::uint32_t>(env.action_size())});
  std::vector<float> discounts;
  int episodes = 0;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (discounts.size() < 70 && std::chrono::steady_clock::now() < deadline) {
    rep.serve_once(answer_join, 10ms);
    if (const auto f = ingest.receive(10ms)) {
      const tr::Status s = decoder.decode(*f);
      ASSERT_TRUE(s.ok()) << s.detail();
      for (std::size_t i = 0; i < decoder.size(); ++i) discounts.push_back(decoder.discount(i));
      episodes += decoder.batch().episodes_size();
    }
  }
  ASSERT_GE(discounts.size(), 70u) << read_text(dir.path() / "actor.log");
  // Per 7-step episode (truncated, never terminal): 5 x gamma^3, then the
  // tail gamma^2, gamma^1, in order.
  const float g = static_cast<float>(config.learner.gamma);
  for (std::size_t i = 0; i < 70; ++i) {
    const std::size_t k = i % 7;
    const float want = k < 5 ? g * g * g : (k == 5 ? g * g : g);
    EXPECT_FLOAT_EQ(discounts[i], want) << "transition " << i;
  }
  EXPECT_GE(episodes, 9);
}

// Issue 2, end to end: on the featherweight wrist (tests/actors/
// featherweight_model.hpp) the random warm-up alone diverges episode after
// episode. Every finished episode reaches the learner flagged; its status,
// /metrics (as metrics.jsonl), episodes.jsonl and summary.json count the same
// number, and the evaluator's records carry diverged_episodes.
TEST(LocalCluster, DivergedEpisodesAreCountedFromActorToLearnerAndEvaluator) {
  TempDir dir("diverged");
  const std::string model = freefloat::testing_support::write_featherweight_model(dir.path());
  const fs::path config = dir.path() / "feather.yaml";
  std::ofstream(config) << "scenario: reach\nscenario_overrides:\n  model: " << model
                        << "\n  physics: fast\n"
                        << R"(seed: 3
envs: 2
learning_starts: 256
random_steps: 2000
updates_per_env_step: 0.1
report_seconds: 0.5
learner:
  hidden: [16, 16]
  batch_size: 32
evaluation:
  every_env_steps: 1000
  episodes: 2
  seed: 5
checkpoint:
  every_seconds: 0
  keep: 2
)";
  const fs::path run = dir.path() / "run";
  const std::string cmd = std::string("timeout 240 ") + FREEFLOAT_BINARY + " train --config " +
                          config.string() +
                          " --actors 1 --envs 2 --max-env-steps 1500 --no-report --run-dir " +
                          run.string() + " > " + (dir.path() / "train.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(dir.path() / "train.log");

  std::ifstream episodes(run / "episodes.jsonl");
  int lines = 0, diverged = 0;
  for (std::string line; std::getline(episodes, line); ++lines) {
    const auto e = nlohmann::json::parse(line);
    for (const char* key : {"env_steps", "actor", "return", "length", "success", "capture_avoid",
                            "wall_seconds", "min_d", "min_theta_deg", "diverged"})
      ASSERT_TRUE(e.contains(key)) << key << " missing in " << line;
    if (e.at("diverged").get<bool>()) {
      ++diverged;
      EXPECT_LT(e.at("length").get<int>(), 400) << line;  // cut short, not the time limit
    }
  }
  EXPECT_GE(diverged, 10) << "the featherweight warm-up should diverge again and again";
  const auto summary = nlohmann::json::parse(read_text(run / "summary.json"));
  EXPECT_EQ(summary.at("episodes").get<int>(), lines);
  EXPECT_EQ(summary.at("episodes_diverged").get<int>(), diverged);
  const auto m = nlohmann::json::parse(metrics_value_line(run));
  EXPECT_DOUBLE_EQ(m.value("freefloat_learner_episodes_diverged_total", -1.0), diverged);
  EXPECT_DOUBLE_EQ(m.value("freefloat_learner_actor_episodes_diverged_total{actor=\"0\"}", -1.0),
                   diverged);
  EXPECT_TRUE(m.contains("freefloat_eval_diverged_episodes"));

  int evals = 0;
  for (const auto& e : fs::directory_iterator(run / "eval")) {
    if (e.path().extension() != ".json") continue;
    const auto j = nlohmann::json::parse(read_text(e.path()));
    ASSERT_TRUE(j.contains("diverged_episodes")) << e.path();
    EXPECT_GE(j.at("diverged_episodes").get<int>(), 0);
    EXPECT_LE(j.at("diverged_episodes").get<int>(), 2);
    for (const auto& r : j.at("per_episode")) EXPECT_TRUE(r.contains("diverged"));
    ++evals;
  }
  EXPECT_GE(evals, 1) << read_text(run / "logs" / "evaluator.log");
  std::ifstream jsonl(run / "metrics.jsonl");
  bool eval_line = false;
  for (std::string line; std::getline(jsonl, line);) {
    if (line.find("\"event\":\"evaluation\"") == std::string::npos) continue;
    eval_line = true;
    EXPECT_TRUE(nlohmann::json::parse(line).at("eval").contains("diverged_episodes")) << line;
  }
  EXPECT_TRUE(eval_line);
  EXPECT_NE(read_text(run / "logs" / "actor-0.log").find("episodes diverged"), std::string::npos);
  EXPECT_NE(
      read_text(dir.path() / "train.log").find("diverged:        " + std::to_string(diverged)),
      std::string::npos)
      << read_text(dir.path() / "train.log");
}

// The learner's status reply carries the same count while it runs.
TEST(LearnerService, StatusCountsDivergedEpisodesLive) {
  TempDir dir("diverged-status");
  const std::string model = freefloat::testing_support::write_featherweight_model(dir.path());
  const fs::path config = dir.path() / "feather.yaml";
  std::ofstream(config) << "scenario: reach\nscenario_overrides:\n  model: " << model
                        << "\n  physics: fast\n"
                        << "seed: 3\nenvs: 2\nlearning_starts: 256\nrandom_steps: 100000\n"
                           "updates_per_env_step: 0.1\nlearner:\n  hidden: [16, 16]\n"
                           "  batch_size: 32\nevaluation:\n  every_env_steps: 0\n";
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process actor(actor_args(ep, 0), dir.path() / "actor.log");
  const auto s = wait_status(
      ep.addresses.requests, [](const auto& st) { return st.episodes_diverged() >= 5; }, 60s);
  EXPECT_GE(s.episodes_diverged(), 5u) << read_text(dir.path() / "actor.log");
  EXPECT_LE(s.episodes_diverged(), s.episodes());
  EXPECT_NE(freefloat::services::status_table(s).find("episodes diverged"), std::string::npos);
  actor.kill(SIGTERM);
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
}

namespace {

int run_command(const std::string& args, const fs::path& log) {
  const std::string cmd =
      std::string("timeout 240 ") + FREEFLOAT_BINARY + " " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::vector<std::string> read_lines(const fs::path& p) {
  std::vector<std::string> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

std::uint64_t newest_snapshot_version(const fs::path& run) {
  std::uint64_t best = 0;
  for (const auto& e : fs::directory_iterator(run / "snapshots")) {
    const std::string n = e.path().filename().string();
    if (n.starts_with("policy-") && n.ends_with(".pb"))
      best = std::max<std::uint64_t>(best, std::stoull(n.substr(7, n.size() - 10)));
  }
  return best;
}

}  // namespace

// `train --resume RUN_DIR` (issue 4): a run trained to a small budget
// continues to a larger one with its own config; counters, snapshot
// versions and episodes.jsonl continue instead of starting over.
TEST(LocalCluster, TrainResumeContinuesCountersSnapshotsAndEpisodes) {
  TempDir dir("train-resume");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  ASSERT_EQ(run_command("train --config " + config.string() +
                            " --actors 1 --envs 2 --max-env-steps 2000 --no-report --run-dir " +
                            run.string(),
                        dir.path() / "first.log"),
            0)
      << read_text(dir.path() / "first.log");
  const auto first = nlohmann::json::parse(read_text(run / "summary.json"));
  const auto first_episodes = read_lines(run / "episodes.jsonl");
  const std::uint64_t first_version = newest_snapshot_version(run);
  const std::string config_before = read_text(run / "config.yaml");
  ASSERT_GE(first.at("env_steps").get<std::int64_t>(), 2000);
  ASSERT_GT(first.at("updates").get<std::int64_t>(), 0);
  ASSERT_FALSE(first_episodes.empty());

  // Refused, naming why, before anything starts.
  const fs::path other = dir.path() / "other.yaml";
  {
    std::string text = kTinyConfig;
    text.replace(text.find("batch_size: 32"), 14, "batch_size: 64");
    std::ofstream(other) << text;
  }
  EXPECT_EQ(run_command("train --resume " + run.string() + " --config " + other.string() +
                            " --max-env-steps 4000",
                        dir.path() / "differs.log"),
            1);
  EXPECT_NE(
      read_text(dir.path() / "differs.log").find("learner.batch_size: 32 in the run, 64 given"),
      std::string::npos)
      << read_text(dir.path() / "differs.log");
  EXPECT_EQ(run_command("train --resume " + run.string() + " --scenario reach3",
                        dir.path() / "scenario.log"),
            1);
  EXPECT_NE(read_text(dir.path() / "scenario.log")
                .find("scenario: reach3-fixed-base in the run, reach3 given"),
            std::string::npos)
      << read_text(dir.path() / "scenario.log");
  EXPECT_EQ(run_command("train --resume " + run.string() + " --single-process --max-env-steps 4000",
                        dir.path() / "single.log"),
            1);
  EXPECT_NE(read_text(dir.path() / "single.log").find("--single-process"), std::string::npos);
  EXPECT_EQ(run_command("train --resume " + run.string() + " --max-env-steps 1000",
                        dir.path() / "spent.log"),
            1);
  EXPECT_NE(read_text(dir.path() / "spent.log").find("budgets count the whole run"),
            std::string::npos)
      << read_text(dir.path() / "spent.log");

  // The same config file as the first run is accepted; only the budget grows.
  ASSERT_EQ(run_command("train --resume " + run.string() + " --config " + config.string() +
                            " --actors 1 --envs 2 --max-env-steps 4000 --no-report",
                        dir.path() / "resume.log"),
            0)
      << read_text(dir.path() / "resume.log") << read_text(run / "logs" / "learner.log");
  const auto second = nlohmann::json::parse(read_text(run / "summary.json"));
  EXPECT_EQ(second.at("resumes").get<int>(), 1);
  EXPECT_GE(second.at("env_steps").get<std::int64_t>(), 4000);
  EXPECT_LT(second.at("env_steps").get<std::int64_t>(), 4000 + 2000)
      << "the budget counts the resumed steps, not 4000 more";
  EXPECT_GT(second.at("updates").get<std::int64_t>(), first.at("updates").get<std::int64_t>());
  EXPECT_GT(second.at("episodes").get<std::int64_t>(), first.at("episodes").get<std::int64_t>());
  EXPECT_GT(second.at("final_policy_version").get<std::uint64_t>(), first_version);
  EXPECT_GT(newest_snapshot_version(run), first_version);
  EXPECT_EQ(read_text(run / "config.yaml"), config_before) << "the run's config must not change";

  // episodes.jsonl was appended to: the first run's lines, then newer ones.
  const auto all = read_lines(run / "episodes.jsonl");
  ASSERT_GT(all.size(), first_episodes.size());
  for (std::size_t i = 0; i < first_episodes.size(); ++i) ASSERT_EQ(all[i], first_episodes[i]);
  EXPECT_EQ(static_cast<std::int64_t>(all.size()), second.at("episodes").get<std::int64_t>());
  EXPECT_GE(nlohmann::json::parse(all.back()).at("env_steps").get<std::int64_t>(),
            first.at("env_steps").get<std::int64_t>());
  // The actors skip the warm-up the first run did (256 random steps, all done).
  EXPECT_NE(read_text(run / "logs" / "actor-0.log").find("random warm-up 0 env steps"),
            std::string::npos)
      << read_text(run / "logs" / "actor-0.log");
  const std::string out = read_text(dir.path() / "resume.log");
  EXPECT_NE(out.find("resuming " + run.string()), std::string::npos) << out;
  EXPECT_NE(out.find("env steps:       " + std::to_string(second.at("env_steps").get<int>())),
            std::string::npos)
      << out;
}

// The compose learner's command: the same flags start a run and, once it has
// a checkpoint, resume it.
TEST(LearnerService, ResumeIfCheckpointStartsFreshThenResumes) {
  TempDir dir("resume-if");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  std::vector<std::string> args = learner_args(config, run);
  args.push_back("--resume-if-checkpoint");
  for (int start = 0; start < 2; ++start) {
    fs::remove(run / "endpoints.json");
    Process learner(args, dir.path() / ("learner" + std::to_string(start) + ".log"));
    const auto ep = wait_for_endpoints(run);
    query_status(ep.addresses.requests);  // up and serving
    learner.kill(SIGTERM);
    ASSERT_EQ(learner.wait(60s), 0)
        << read_text(dir.path() / ("learner" + std::to_string(start) + ".log"));
    const auto summary = nlohmann::json::parse(read_text(run / "summary.json"));
    EXPECT_EQ(summary.at("resumes").get<int>(), start);
  }
}
