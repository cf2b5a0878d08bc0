// Multi-process tests of the cluster services on loopback (issue 4,
// "Reliability" and "Bad input"): real `freefloat learner|actor|train`
// processes, bounded in time.
#include "freefloat/services/cluster.hpp"
#include "freefloat/services/client.hpp"
#include "freefloat/transport/codec.hpp"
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
#include <sstream>
#include <string>
#include <thread>
#include <vector>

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
  TempDir dir("train");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  const std::string cmd = std::string("timeout 240 ") + FREEFLOAT_BINARY + " train --config " +
                          config.string() + " --actors 2 --envs 2 --max-env-steps 3000 --run-dir " +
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
  EXPECT_GE(summary.at("env_steps").get<std::int64_t>(), 3000);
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
  // Restart: it joins and sends again, with the newest weights.
  const auto restart = std::chrono::steady_clock::now();
  a1 = std::make_unique<Process>(actor_args(ep, 1), dir.path() / "a1b.log");
  // Frames the killed actor left in the learner's socket queue still arrive,
  // so first wait for the new process's join.
  for (int i = 0;
       i < 600 && read_text(dir.path() / "a1b.log").find("joined run") == std::string::npos; ++i)
    std::this_thread::sleep_for(50ms);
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
  const double rejoin_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - restart).count();
  EXPECT_LT(rejoin_s, 30.0);
  const std::string log = read_text(dir.path() / "a1b.log");
  EXPECT_NE(log.find("joined run"), std::string::npos) << log;
  EXPECT_EQ(log.find("weights version 1:"), std::string::npos)
      << "restarted actor got the initial weights, not the current ones: " << log;
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
  EXPECT_TRUE(fs::exists(run / "summary.json"));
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
  for (int i = 0; i < 4; ++i) builder.add(o, act, 1.0f, o, false, false);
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
