// The learner's request channel against real `freefloat learner` processes
// on loopback: joins, status, snapshot pulls (`freefloat pull`) and the
// evaluations it reports.
#include "cluster_support.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/policy/random_policy.hpp"
#include "freefloat/policy/snapshot.hpp"

// `freefloat pull` (its contract flags) writes a verified snapshot, and
// against silence it gives up after its --timeout-ms x 3 attempts, naming them.
TEST(PullCli, WritesTheLatestOrTheBestSnapshotAndSilenceEndsWithTheAttemptsNamed) {
  TempDir dir("pull");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process actor(actor_args(ep, 0), dir.path() / "a0.log");
  const auto s = wait_status(
      ep.addresses.requests, [](const auto& st) { return st.latest_snapshot_version() > 0; }, 90s);
  ASSERT_GT(s.latest_snapshot_version(), 0u) << read_text(dir.path() / "learner.log");
  const fs::path out = dir.path() / "pulled.pb";
  Process pull(
      {"pull", "--requests", ep.addresses.requests, "--out", out.string(), "--timeout-ms", "3000"},
      dir.path() / "pull.log");
  ASSERT_EQ(pull.wait(60s), 0) << read_text(dir.path() / "pull.log");
  EXPECT_NE(read_text(dir.path() / "pull.log").find("wrote " + out.string()), std::string::npos);
  const auto snapshot = freefloat::policy::load_snapshot(out.string());  // verified on read
  EXPECT_GE(snapshot.metadata.policy_version, s.latest_snapshot_version());

  // --best: before any evaluation a clear error and nothing written; once the
  // run has a best (what the evaluator keeps, written here by hand), that one.
  const fs::path best_out = dir.path() / "best.pb";
  Process no_best(
      {"pull", "--requests", ep.addresses.requests, "--out", best_out.string(), "--best"},
      dir.path() / "no-best.log");
  EXPECT_EQ(no_best.wait(60s), 1);
  EXPECT_NE(read_text(dir.path() / "no-best.log").find("no snapshot evaluated yet"),
            std::string::npos)
      << read_text(dir.path() / "no-best.log");
  EXPECT_FALSE(fs::exists(best_out));
  freefloat::evaluator::EvalSummary figures;
  figures.episodes = 2;
  figures.success_rate = 0.5;
  freefloat::training::update_best_snapshot(run.string(), snapshot, figures);
  Process pull_best(
      {"pull", "--requests", ep.addresses.requests, "--out", best_out.string(), "--best"},
      dir.path() / "best.log");
  ASSERT_EQ(pull_best.wait(60s), 0) << read_text(dir.path() / "best.log");
  EXPECT_NE(read_text(dir.path() / "best.log")
                .find("(policy version " + std::to_string(snapshot.metadata.policy_version) +
                      ", the run's best)"),
            std::string::npos)
      << read_text(dir.path() / "best.log");
  EXPECT_EQ(freefloat::policy::load_snapshot(best_out.string()).metadata.policy_version,
            snapshot.metadata.policy_version);
  // A torn best file is refused by the learner, never sent.
  freefloat::common::write_file_atomically((run / "snapshots" / "best").string(), "torn");
  Process torn({"pull", "--requests", ep.addresses.requests, "--out",
                (dir.path() / "torn.pb").string(), "--best"},
               dir.path() / "torn.log");
  EXPECT_EQ(torn.wait(60s), 1);
  EXPECT_NE(read_text(dir.path() / "torn.log").find("best snapshot cannot be read"),
            std::string::npos)
      << read_text(dir.path() / "torn.log");
  EXPECT_FALSE(fs::exists(dir.path() / "torn.pb"));
  Process both({"pull", "--requests", ep.addresses.requests, "--out", best_out.string(), "--best",
                "--version", "1"},
               dir.path() / "both.log");
  EXPECT_NE(both.wait(60s), 0);
  {  // The learner itself refuses a request for both.
    namespace tr = freefloat::transport;
    tr::Context ctx;
    tr::RequestClient client(ctx, ep.addresses.requests,
                             {.timeout = 3000ms, .attempts = 3, .socket = {}});
    freefloat::proto::Request request;
    *request.mutable_header() = tr::make_header("", 0);
    request.mutable_snapshot()->set_version(1);
    request.mutable_snapshot()->set_best(true);
    const auto answer = client.request(tr::encode(request));
    ASSERT_TRUE(answer.has_value());
    freefloat::proto::Reply reply;
    ASSERT_TRUE(tr::decode_reply(*answer, tr::Expectations{}, reply).ok());
    ASSERT_TRUE(reply.has_error());
    EXPECT_EQ(reply.error().code(), freefloat::proto::ERROR_BAD_REQUEST);
    EXPECT_NE(reply.error().message().find("not both"), std::string::npos);
  }
  actor.kill(SIGTERM);
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);

  // Nobody answers on this port (the learner is gone): a clear error, soon.
  Process silent({"pull", "--requests", ep.addresses.requests, "--out",
                  (dir.path() / "never.pb").string(), "--timeout-ms", "150"},
                 dir.path() / "silent.log");
  EXPECT_NE(silent.wait(30s), 0);
  const std::string said = read_text(dir.path() / "silent.log");
  EXPECT_NE(said.find("3 attempts of 150 ms"), std::string::npos) << said;
  EXPECT_FALSE(fs::exists(dir.path() / "never.pb"));
}

// A peer that joins over and over does not flood the learner's log: at most
// 10 join lines per 10 s; freefloat_learner_joins_total counts every join.
TEST(LearnerService, JoinLinesAreRateLimitedAndEveryJoinIsCounted) {
  TempDir dir("joins");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  freefloat::transport::Context ctx;
  freefloat::transport::RequestClient client(ctx, ep.addresses.requests,
                                             {.timeout = 2000ms, .attempts = 3, .socket = {}});
  const auto ask = [&](freefloat::proto::Request& req) {
    *req.mutable_header() = freefloat::transport::make_header("", 0);
    const auto answer = client.request(freefloat::transport::encode(req));
    EXPECT_TRUE(answer.has_value());
    freefloat::proto::Reply reply;
    if (answer) {
      const auto st =
          freefloat::transport::decode_reply(*answer, freefloat::transport::Expectations{}, reply);
      // Asked with wildcards, the learner's reply carries its own hash: parsed
      // in full, refused only for that (as the actor's discovery join does).
      EXPECT_TRUE(st.ok() || st.reason() == freefloat::transport::RejectReason::kConfigHash)
          << st.detail();
    }
    return reply;
  };
  // Discovery (dims and hash 0) tells the run's hash and dims; not logged.
  freefloat::proto::Request discover;
  discover.mutable_join()->set_actor_id(0);
  const freefloat::proto::Reply found = ask(discover);
  ASSERT_TRUE(found.has_join()) << found.DebugString();
  const auto& layers = found.join().weights().policy().layers();
  ASSERT_GT(layers.size(), 0);
  constexpr int kJoins = 30;
  for (int i = 0; i < kJoins; ++i) {
    freefloat::proto::Request join;
    auto* j = join.mutable_join();
    j->set_actor_id(static_cast<std::uint32_t>(i));
    j->set_obs_dim(layers[0].inputs());
    j->set_act_dim(layers[layers.size() - 1].outputs());
    j->set_config_hash(found.join().config_hash());
    j->set_pid(1000 + static_cast<std::uint32_t>(i));
    ASSERT_TRUE(ask(join).has_join()) << "join " << i;
  }
  const auto joins_total = [&] {
    const std::string line = metrics_value_line(run);
    if (line.empty()) return 0.0;
    return nlohmann::json::parse(line).value("freefloat_learner_joins_total", 0.0);
  };
  for (int i = 0; i < 100 && joins_total() < kJoins; ++i) std::this_thread::sleep_for(100ms);
  EXPECT_EQ(joins_total(), kJoins);
  const std::string log = read_text(dir.path() / "learner.log");
  std::size_t lines = 0;
  for (std::size_t at = log.find(" joined (pid "); at != std::string::npos;
       at = log.find(" joined (pid ", at + 1)) {
    ++lines;
  }
  EXPECT_EQ(lines, 10u) << log;
}

namespace {

// An evaluation report as the evaluator sends it: `episodes` results.
freefloat::proto::Request evaluation_report(std::uint64_t version, int episodes, double success) {
  freefloat::proto::Request request;
  *request.mutable_header() = freefloat::transport::make_header("", 0);
  auto* r = request.mutable_evaluation();
  r->set_policy_version(version);
  auto* e = r->mutable_summary();
  e->set_scenario("reach3-fixed-base");
  e->set_episodes(static_cast<std::uint32_t>(episodes));
  e->set_success_rate(success);
  e->set_capture_avoid_rate(success);
  e->set_min_d_mean(0.05);
  e->set_min_theta_deg_mean(4.5);
  e->set_time_to_capture_mean(-1);
  for (int i = 0; i < episodes; ++i) {
    auto* x = e->add_results();
    x->set_seed(static_cast<std::uint64_t>(i));
    x->set_time_to_capture(-1);
    for (int k = 0; k < 3; ++k) x->add_target_position(1.0);
  }
  return request;
}

freefloat::proto::Reply ask(freefloat::transport::RequestClient& client,
                            const freefloat::proto::Request& request) {
  namespace tr = freefloat::transport;
  const auto answer = client.request(tr::encode(request));
  freefloat::proto::Reply reply;
  EXPECT_TRUE(answer.has_value());
  if (answer) {
    EXPECT_TRUE(tr::decode_reply(*answer, tr::Expectations{}, reply).ok());
  }
  return reply;
}

}  // namespace

// The evaluator's reports over the request socket: recorded once each in the
// run directory (eval/, snapshots/best, metrics.jsonl) and in the status and
// metrics; a report of a snapshot the run does not have, or a malformed one,
// is refused with the reason.
TEST(LearnerService, EvaluationReportsAreRecordedOnceAndBadOnesAreRefused) {
  TempDir dir("evalreports");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process actor(actor_args(ep, 0), dir.path() / "a0.log");
  const auto st = wait_status(
      ep.addresses.requests, [](const auto& s) { return s.latest_snapshot_version() > 0; }, 90s);
  const std::uint64_t v = st.latest_snapshot_version();
  ASSERT_GT(v, 0u) << read_text(dir.path() / "learner.log");
  namespace tr = freefloat::transport;
  tr::Context ctx;
  tr::RequestClient client(ctx, ep.addresses.requests,
                           {.timeout = 5000ms, .attempts = 3, .socket = {}});

  freefloat::proto::Reply reply = ask(client, evaluation_report(v, 4, 0.75));
  ASSERT_TRUE(reply.has_evaluation()) << reply.DebugString();
  EXPECT_TRUE(reply.evaluation().is_best());
  EXPECT_EQ(reply.evaluation().best_version(), v);
  EXPECT_FALSE(reply.evaluation().already_recorded());
  const std::string name = "policy-" + std::to_string(v);
  const auto recorded = nlohmann::json::parse(read_text(run / "eval" / (name + ".json")));
  EXPECT_DOUBLE_EQ(recorded.at("success_rate").get<double>(), 0.75);
  EXPECT_EQ(freefloat::policy::load_snapshot((run / "snapshots" / "best").string())
                .metadata.policy_version,
            v);
  EXPECT_NE(read_text(run / "metrics.jsonl").find(R"("event":"evaluation")"), std::string::npos);
  const auto s = wait_status(
      ep.addresses.requests, [&](const auto& x) { return x.eval_policy_version() == v; }, 30s);
  EXPECT_DOUBLE_EQ(s.eval_success_rate(), 0.75);

  // The same report again (a reply lost on the way): acknowledged, not recorded twice.
  reply = ask(client, evaluation_report(v, 4, 0.75));
  ASSERT_TRUE(reply.has_evaluation());
  EXPECT_TRUE(reply.evaluation().already_recorded());
  // A version the run never wrote.
  reply = ask(client, evaluation_report(v + 1000000, 4, 0.5));
  ASSERT_TRUE(reply.has_error());
  EXPECT_EQ(reply.error().code(), freefloat::proto::ERROR_NOT_FOUND);
  // Malformed reports, each refused naming what is wrong.
  auto short_of_results = evaluation_report(v, 4, 0.5);
  short_of_results.mutable_evaluation()->mutable_summary()->mutable_results()->RemoveLast();
  auto not_a_number = evaluation_report(v, 4, std::nan(""));
  auto above_one = evaluation_report(v, 4, 1.5);
  auto no_target = evaluation_report(v, 1, 0.0);
  no_target.mutable_evaluation()->mutable_summary()->mutable_results(0)->clear_target_position();
  for (const auto& [bad, why] : std::vector<std::pair<freefloat::proto::Request, std::string>>{
           {short_of_results, "3 episode results"},
           {not_a_number, "NaN or Inf"},
           {above_one, "outside [0, 1]"},
           {no_target, "3-value target position"},
           {evaluation_report(0, 4, 0.5), "policy version 0"}}) {
    reply = ask(client, bad);
    ASSERT_TRUE(reply.has_error()) << why;
    EXPECT_EQ(reply.error().code(), freefloat::proto::ERROR_BAD_REQUEST) << why;
    EXPECT_NE(reply.error().message().find(why), std::string::npos) << reply.error().message();
  }
  actor.kill(SIGTERM);
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
  const auto j = nlohmann::json::parse(metrics_value_line(run));
  EXPECT_DOUBLE_EQ(j.value("freefloat_eval_policy_version", 0.0), static_cast<double>(v));
  EXPECT_DOUBLE_EQ(j.value("freefloat_eval_success_ratio", 0.0), 0.75);
  EXPECT_DOUBLE_EQ(j.value("freefloat_eval_min_distance_meters", 0.0), 0.05);
  EXPECT_DOUBLE_EQ(j.value("freefloat_learner_evaluations_total", 0.0), 1.0);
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
  EXPECT_NE(freefloat::client::status_table(s).find("episodes diverged"), std::string::npos);
  actor.kill(SIGTERM);
  learner.kill(SIGTERM);
  EXPECT_EQ(learner.wait(60s), 0);
}

// A learner built before SnapshotRequest.best ignores the field and sends its
// latest: `pull --best` must refuse that rather than write the wrong policy.
TEST(PullCli, AnOlderLearnerThatIgnoresBestIsRefusedAndNothingIsWritten) {
  namespace tr = freefloat::transport;
  TempDir dir("pull-old");
  freefloat::policy::RandomPolicyOptions po;
  po.observation_size = 9;
  po.action_size = 3;
  po.hidden = {8};
  const std::string file =
      freefloat::policy::serialize_snapshot(freefloat::policy::make_random_snapshot(po));
  tr::Context ctx;
  tr::ReplyServer rep(ctx, "tcp://127.0.0.1:*");
  const fs::path out = dir.path() / "best.pb";
  Process pull({"pull", "--requests", rep.endpoint(), "--out", out.string(), "--best",
                "--timeout-ms", "3000"},
               dir.path() / "pull.log");
  bool asked_for_best = false;
  const auto answer_as_before = [&](std::string_view frame, std::string& reply_frame) {
    freefloat::proto::Request request;
    asked_for_best = request.ParseFromArray(frame.data(), static_cast<int>(frame.size())) &&
                     request.snapshot().best();
    freefloat::proto::Reply reply;
    *reply.mutable_header() = tr::make_header("old", 0);
    reply.mutable_snapshot()->set_version(7);
    reply.mutable_snapshot()->set_snapshot_file(file);  // no `best` echo
    tr::encode(reply, reply_frame);
  };
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (!rep.serve_once(answer_as_before, 100ms) && std::chrono::steady_clock::now() < deadline) {
  }
  EXPECT_TRUE(asked_for_best);
  EXPECT_EQ(pull.wait(60s), 1);
  EXPECT_NE(read_text(dir.path() / "pull.log").find("does not know the best snapshot"),
            std::string::npos)
      << read_text(dir.path() / "pull.log");
  EXPECT_FALSE(fs::exists(out));
}

// At the end of a run the learner waits for its evaluator's score of the
// final snapshot, so snapshots/best covers the whole run; an evaluator that
// has gone is not waited for.
TEST(LearnerService, AtTheEndItWaitsForTheEvaluatorsFinalScoreButNotForOneThatIsGone) {
  TempDir dir("final-eval");
  const fs::path config = write_config(dir.path());
  const auto run_with_evaluator = [&](const fs::path& run, bool kill_evaluator) {
    auto args = learner_args(config, run);
    args.insert(args.end(), {"--max-env-steps", "3000"});
    Process learner(args, run.string() + "-learner.log");
    const auto ep = wait_for_endpoints(run);
    Process evaluator({"evaluator", "--requests", ep.addresses.requests},
                      run.string() + "-evaluator.log");
    for (int i = 0; i < 300 && learner.log().find("an evaluator is attached") == std::string::npos;
         ++i)
      std::this_thread::sleep_for(50ms);
    EXPECT_NE(learner.log().find("an evaluator is attached"), std::string::npos) << learner.log();
    if (kill_evaluator) evaluator.kill(SIGKILL);
    Process actor(actor_args(ep, 0), run.string() + "-actor.log");
    const auto started = std::chrono::steady_clock::now();
    EXPECT_EQ(learner.wait(120s), 0) << learner.log();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    actor.kill(SIGTERM);
    evaluator.kill(SIGTERM);
    evaluator.wait(60s);
    return std::make_pair(learner.log(), seconds);
  };
  {
    const fs::path run = dir.path() / "kept";
    const auto [log, seconds] = run_with_evaluator(run, false);
    EXPECT_NE(log.find("waiting for the evaluator's score of the final snapshot"),
              std::string::npos)
        << log;
    const auto summary = nlohmann::json::parse(read_text(run / "summary.json"));
    const auto final_version = summary.at("final_policy_version").get<std::uint64_t>();
    EXPECT_TRUE(fs::exists(run / "eval" / ("policy-" + std::to_string(final_version) + ".json")))
        << log << read_text(run.string() + "-evaluator.log");
  }
  {
    const fs::path run = dir.path() / "gone";
    const auto [log, seconds] = run_with_evaluator(run, true);
    EXPECT_NE(log.find("the evaluator stopped asking"), std::string::npos) << log;
    EXPECT_LT(seconds, 90.0);  // not the 600 s timeout
  }
}
