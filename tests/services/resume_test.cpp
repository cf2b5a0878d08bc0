// Recovery of the cluster: a killed learner resumed from its checkpoint,
// `train --resume`, and `learner --resume-if-checkpoint`.
#include "cluster_support.hpp"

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

// `train --resume RUN_DIR`: a run trained to a small budget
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

  // Progress rates are per interval between two samples: the first line
  // after a resume has none to compare with and says 0, instead of the
  // resumed totals divided by the milliseconds since the restart.
  {
    std::istringstream lines(read_text(dir.path() / "resume.log"));
    std::vector<double> rates;
    for (std::string line; std::getline(lines, line);) {
      const auto at = line.find(" steps/s");
      if (at == std::string::npos) continue;
      const auto begin = line.rfind(' ', at - 1) + 1;
      rates.push_back(std::stod(line.substr(begin, at - begin)));
    }
    ASSERT_FALSE(rates.empty()) << read_text(dir.path() / "resume.log");
    EXPECT_EQ(rates.front(), 0.0) << read_text(dir.path() / "resume.log");
  }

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

  // Both trainers run the same learner loop: the cluster's run goes on in one
  // process from the same checkpoint, counters and versions continuing.
  ASSERT_EQ(run_command("train --resume " + run.string() +
                            " --single-process --max-env-steps 5000 --no-report",
                        dir.path() / "single.log"),
            0)
      << read_text(dir.path() / "single.log");
  const auto third = nlohmann::json::parse(read_text(run / "summary.json"));
  EXPECT_EQ(third.at("resumes").get<int>(), 2);
  EXPECT_GE(third.at("env_steps").get<std::int64_t>(), 5000);
  EXPECT_GT(third.at("updates").get<std::int64_t>(), second.at("updates").get<std::int64_t>());
  EXPECT_GT(third.at("final_policy_version").get<std::uint64_t>(),
            second.at("final_policy_version").get<std::uint64_t>());
  EXPECT_EQ(read_text(run / "config.yaml"), config_before);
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

TEST(LocalCluster, ALearnerThatDiesIsResumedFromItsCheckpointAndTheRunFinishes) {
  // libzmq 4.3.4 can abort a learner (docs/operations.md, "Known
  // limitations"); `train` resumes it as compose's on-failure restart does.
  TempDir dir("train-restart");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process train({"train", "--config", config.string(), "--actors", "1", "--envs", "2",
                 "--max-env-steps", "12000", "--run-dir", run.string()},
                dir.path() / "train.log");
  const auto ep = wait_for_endpoints(run);
  ASSERT_GT(ep.pid, 0);
  std::int64_t ckpt_updates = 0;
  for (int i = 0; i < 1200 && ckpt_updates < 50; ++i) {
    std::this_thread::sleep_for(50ms);
    newest_checkpoint(run, &ckpt_updates);
  }
  ASSERT_GE(ckpt_updates, 50) << read_text(dir.path() / "train.log");
  ASSERT_EQ(::kill(ep.pid, SIGABRT), 0);

  ASSERT_EQ(train.wait(240s), 0) << read_text(dir.path() / "train.log");
  const std::string log = read_text(dir.path() / "train.log");
  EXPECT_NE(log.find("[train] the learner exited (killed by signal 6"), std::string::npos) << log;
  EXPECT_NE(log.find("restarting the learner from its newest checkpoint (1 of at most 3)"),
            std::string::npos)
      << log;
  // The resumed learner finished the whole budget and wrote its summary.
  const auto summary = nlohmann::json::parse(read_text(run / "summary.json"));
  EXPECT_GE(summary.at("env_steps").get<std::int64_t>(), 12000);
  EXPECT_TRUE(fs::exists(run / "snapshots" / "latest"));
}
