// Multi-process tests of the cluster services on loopback
// (reliability and bad input): real `freefloat learner|actor|train`
// processes, bounded in time.
#include "../support/metrics_client.hpp"
#include "cluster_support.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/policy/random_policy.hpp"
#include "freefloat/policy/snapshot.hpp"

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
  double best_success = -1.0;
  for (const auto& e : fs::directory_iterator(run / "eval")) {
    const auto j = nlohmann::json::parse(read_text(e.path()));
    EXPECT_EQ(j.at("episodes").get<int>(), 2);
    best_success = std::max(best_success, j.at("success_rate").get<double>());
    ++evals;
  }
  EXPECT_GE(evals, 1) << read_text(run / "logs" / "evaluator.log");
  // The evaluator keeps the best-ranked snapshot beside the newest.
  const auto best = nlohmann::json::parse(read_text(run / "best.json"));
  EXPECT_EQ(best.at("success_rate").get<double>(), best_success);
  EXPECT_EQ(freefloat::policy::load_snapshot((run / "snapshots" / "best").string())
                .metadata.policy_version,
            best.at("policy_version").get<std::uint64_t>());
  EXPECT_NE(read_text(dir.path() / "train.log")
                .find("best policy:     " + (run / "snapshots" / "best").string()),
            std::string::npos);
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

// Decisions held over 4 control steps through the whole cluster: actors
// ask the weights for decisions and damp them every step, the learner
// writes the interval into its snapshots, the evaluator scores them.
TEST(LocalCluster, HeldDecisionsRunFromActorsToEvaluatorAndTheSnapshotsRecordThem) {
  TempDir dir("held");
  std::string text = kTinyConfig;
  const std::string block = "learner:\n";
  text.replace(text.find(block), block.size(),
               block + "  decision_interval: 4\n  joint_rate_feedback: [0.5, 0.5, 0.5]\n");
  const fs::path config = dir.path() / "held.yaml";
  std::ofstream(config) << text;
  const fs::path run = dir.path() / "run";
  const std::string cmd = std::string("timeout 240 ") + FREEFLOAT_BINARY + " train --config " +
                          config.string() + " --actors 1 --envs 2 --max-env-steps 4000 --run-dir " +
                          run.string() + " > " + (dir.path() / "train.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(dir.path() / "train.log");
  const auto snapshot = freefloat::policy::load_snapshot((run / "snapshots" / "latest").string());
  EXPECT_EQ(snapshot.decision_interval, 4);
  EXPECT_FALSE(snapshot.rate_feedback.empty());
  int evals = 0;
  for (const auto& e : fs::directory_iterator(run / "eval")) {
    EXPECT_EQ(nlohmann::json::parse(read_text(e.path())).at("episodes").get<int>(), 2);
    ++evals;
  }
  EXPECT_GE(evals, 1) << read_text(run / "logs" / "evaluator.log");
  const auto summary = nlohmann::json::parse(read_text(run / "summary.json"));
  const auto learner_steps = summary.at("env_steps").get<std::int64_t>();
  EXPECT_GE(learner_steps, 4000);
  EXPECT_GT(summary.at("updates").get<std::int64_t>(), 0);
  // The learner counts control steps, not transitions (one per 4 steps).
  // Had it counted transitions, the actor would have stepped about four
  // times what the learner counted; batches still in flight when the run
  // stops (more of them on a loaded machine) are control steps the learner
  // never saw, so the bound is a factor, not an offset.
  const std::string actor_log = read_text(run / "logs" / "actor-0.log");
  const auto at = actor_log.find("stopped: ");
  ASSERT_NE(at, std::string::npos) << actor_log;
  const std::int64_t actor_steps = std::stoll(actor_log.substr(at + 9));
  EXPECT_GE(actor_steps, learner_steps) << actor_log;
  EXPECT_LT(actor_steps, 2 * learner_steps) << actor_log;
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
  // second of starting, measured from the spawn to its join line.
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

// A learner that may ingest only a trickle (8 updates per env step) holds
// its actor back: the actor waits instead of stepping on, so it is never
// more than its bounded queue plus the few frames libzmq holds ahead of the
// learner's env-step count, and it drops nothing. (Before the ingest fix the
// actor ran ahead by thousands of frames.) The network is (64, 64), not
// larger: the window lets go when acks stop for 2 s (a learner that is
// away), and with (256, 256) under ASan on a loaded 2-core host one frame's
// 256 updates took that long (measured), which is the fallback working,
// not the window failing. With (64, 64) the learner still takes about a
// quarter of the env steps per second the actor could make (530 vs ~2 000,
// Release on the loaded 2-core VM), so the actor waits thousands of times.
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
  hidden: [64, 64]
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
  // Eight updates per env step: the learner is the bottleneck, and says so.
  const double busy = query_status(ep.addresses.requests).update_busy_ratio();
  EXPECT_GT(busy, 0.3);
  EXPECT_LE(busy, 1.0);
  actor.kill(SIGTERM);
  ASSERT_EQ(actor.wait(30s), 0) << read_text(dir.path() / "a0.log");
  const std::string log = read_text(dir.path() / "a0.log");
  const auto at = log.find("stopped: ");
  ASSERT_NE(at, std::string::npos) << log;
  const std::int64_t actor_steps = std::stoll(log.substr(at + 9));
  EXPECT_NE(log.find(" 0 dropped"), std::string::npos) << log;
  // It waited on its ingest window (the learner's acks), not on a full queue.
  const auto waits_at = log.find(" window waits", at);
  ASSERT_NE(waits_at, std::string::npos) << log;
  const auto waits_from = log.rfind(' ', waits_at - 1) + 1;
  EXPECT_GT(std::stoll(log.substr(waits_from, waits_at - waits_from)), 0) << log;
  const auto s = query_status(ep.addresses.requests);
  // The ingest window (4 frames unacknowledged, the actor's default) + the
  // batch being filled + what one step can seal (2 frames), 32 transitions =
  // 32 env steps each; 25 % slack. Before the window the bound had to count
  // the ring (64 frames), both libzmq pipes and both kernel buffers: ~3 800
  // env steps.
  const std::int64_t bound = (4 + 1 + 2) * 32 * 5 / 4;
  EXPECT_LE(actor_steps - static_cast<std::int64_t>(s.env_steps()), bound)
      << "actor " << actor_steps << " env steps, learner " << s.env_steps();
  // The data the learner trains on was acted by recent weights: lag of the
  // newest batch at most the window's transitions x updates per env step
  // (8 here), plus one publish interval (20 updates) and slack.
  const auto j_lag = [&] {
    const auto j = nlohmann::json::parse(metrics_value_line(run));
    return j.value("freefloat_learner_ingest_lag_updates", -1.0);
  };
  const double lag = j_lag();
  EXPECT_GE(lag, 0.0);
  EXPECT_LE(lag, (4 + 2) * 32 * 8 * 5 / 4 + 20) << "ingest lag " << lag << " updates";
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
  const std::string valid = another_runs_batch();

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
    // A learner behind on a loaded host may hold the pipe full for a while
    // (its ingest has a high-water mark): retry, so every frame arrives.
    for (int attempt = 0; attempt < 30; ++attempt) {
      if (push.send(frame, 2000ms) == freefloat::transport::SendResult::kSent) {
        ++sent;
        break;
      }
    }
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

// A learner with room for one actor id: a second id is refused (counted,
// logged) while the first keeps sending, and takes the place once the first
// has been silent --forget-actors-after seconds, its per-actor series gone.
TEST(LearnerService, ActorIdsBeyondMaxActorsAreRefusedUntilASilentOneIsForgotten) {
  using freefloat::testing_support::http_get;
  using freefloat::testing_support::metric;
  TempDir dir("max-actors");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  auto args = learner_args(config, run);
  for (const char* a : {"--max-actors", "1", "--forget-actors-after", "3"}) args.push_back(a);
  Process learner(args, dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  const int port = std::stoi(ep.metrics_url.substr(ep.metrics_url.rfind(':') + 1));
  auto a0 = std::make_unique<Process>(actor_args(ep, 0), dir.path() / "a0.log");
  auto s = wait_status(
      ep.addresses.requests, [](const auto& st) { return find_actor(st, 0) != nullptr; }, 60s);
  ASSERT_NE(find_actor(s, 0), nullptr) << read_text(dir.path() / "learner.log");
  Process a7(actor_args(ep, 7), dir.path() / "a7.log");
  const auto refused = [&] {
    return metric(http_get(port, "/metrics"),
                  "freefloat_learner_batches_refused_too_many_actors_total")
        .value_or(0.0);
  };
  for (int i = 0; i < 300 && refused() < 1.0; ++i) std::this_thread::sleep_for(100ms);
  EXPECT_GE(refused(), 1.0) << read_text(dir.path() / "learner.log");
  s = query_status(ep.addresses.requests);
  EXPECT_EQ(s.actors_size(), 1);
  EXPECT_NE(find_actor(s, 0), nullptr);
  EXPECT_NE(read_text(dir.path() / "learner.log").find("refused a batch from actor 7"),
            std::string::npos);

  a0->kill(SIGKILL);
  a0.reset();
  s = wait_status(
      ep.addresses.requests, [](const auto& st) { return find_actor(st, 7) != nullptr; }, 60s);
  ASSERT_NE(find_actor(s, 7), nullptr) << read_text(dir.path() / "learner.log");
  EXPECT_EQ(find_actor(s, 0), nullptr);
  const std::string text = http_get(port, "/metrics");
  EXPECT_EQ(metric(text, "freefloat_learner_actors_forgotten_total").value_or(0.0), 1.0) << text;
  EXPECT_EQ(text.find("freefloat_learner_actor_transitions_total{actor=\"0\"}"), std::string::npos)
      << text;
  EXPECT_NE(text.find("freefloat_learner_actor_transitions_total{actor=\"7\"}"), std::string::npos)
      << text;
  EXPECT_NE(read_text(dir.path() / "learner.log").find("forgot actor 0"), std::string::npos);
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
  EXPECT_NE(
      read_text(dir.path() / "learner.log").find("batches refused (more than max_actors ids)"),
      std::string::npos);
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

// --allow-remote without CURVE keys is refused unless --insecure asks for
// the open bind; with it the learner binds every interface and runs.
TEST(Cli, AllowRemoteWithoutCurveNeedsInsecure) {
  TempDir dir("insecure");
  const fs::path config = write_config(dir.path());
  const std::vector<std::string> args = {"learner",
                                         "--config",
                                         config.string(),
                                         "--run-dir",
                                         (dir.path() / "run").string(),
                                         "--ingest",
                                         "tcp://0.0.0.0:*",
                                         "--broadcast",
                                         "tcp://0.0.0.0:*",
                                         "--requests",
                                         "tcp://0.0.0.0:*",
                                         "--allow-remote",
                                         "--max-minutes",
                                         "0.01"};
  Process refused(args, dir.path() / "refused.log");
  EXPECT_EQ(refused.wait(60s), 1);
  const std::string log = read_text(dir.path() / "refused.log");
  EXPECT_NE(log.find("learner: --allow-remote without CURVE"), std::string::npos) << log;
  EXPECT_NE(log.find("--insecure"), std::string::npos) << log;
  std::vector<std::string> open = args;
  open.push_back("--insecure");
  Process learner(open, dir.path() / "open.log");
  EXPECT_EQ(learner.wait(60s), 0) << read_text(dir.path() / "open.log");
  EXPECT_NE(read_text(dir.path() / "open.log").find("ingest tcp://0.0.0.0:"), std::string::npos)
      << read_text(dir.path() / "open.log");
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

// n-step returns: the actor sends each transition's bootstrap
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

// End to end: on the featherweight wrist (tests/actors/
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
