// `freefloat actor --metrics` and `freefloat evaluator --metrics`: their
// Prometheus series, /healthz and /readyz, served while they run against a
// real learner.
#include "cluster_support.hpp"

#include "../support/metrics_client.hpp"

#include <gmock/gmock.h>

namespace {

using freefloat::testing_support::http_get;

// The port of the "metrics http://127.0.0.1:PORT" line of a log; 0 if none yet.
int logged_port(const fs::path& log_file) {
  for (int i = 0; i < 400; ++i) {
    if (const int port = freefloat::testing_support::logged_metrics_port(read_text(log_file)))
      return port;
    std::this_thread::sleep_for(25ms);
  }
  return 0;
}

double series(const std::string& exposition, const std::string& name) {
  return freefloat::testing_support::metric(exposition, name).value_or(-1.0);
}

TEST(ActorService, MetricsHealthAndReadinessAreServedWhileItRuns) {
  TempDir dir("actor-metrics");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  std::vector<std::string> args = actor_args(ep, 0);
  args.insert(args.end(), {"--metrics", "127.0.0.1:0"});
  Process actor(args, dir.path() / "actor.log");
  const int port = logged_port(dir.path() / "actor.log");
  ASSERT_GT(port, 0) << read_text(dir.path() / "actor.log");
  // Joined and stepping: ready, healthy, counters rising.
  std::string metrics;
  for (int i = 0; i < 400; ++i) {
    metrics = http_get(port, "/metrics");
    if (series(metrics, "freefloat_actor_batches_sent_total") > 2) break;
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_GT(series(metrics, "freefloat_actor_env_steps_total"), 0.0) << metrics;
  EXPECT_GT(series(metrics, "freefloat_actor_batches_sent_total"), 2.0) << metrics;
  EXPECT_GE(series(metrics, "freefloat_actor_weights_version"), 0.0) << metrics;
  EXPECT_GE(series(metrics, "freefloat_actor_batches_dropped_total"), 0.0) << metrics;
  EXPECT_THAT(http_get(port, "/readyz"), ::testing::HasSubstr("200"));
  EXPECT_THAT(http_get(port, "/healthz"), ::testing::HasSubstr("200"));
  const double steps = series(metrics, "freefloat_actor_env_steps_total");
  std::this_thread::sleep_for(500ms);
  EXPECT_GT(series(http_get(port, "/metrics"), "freefloat_actor_env_steps_total"), steps);

  // Before it has joined (no learner there): alive but not ready.
  std::vector<std::string> lonely = actor_args(ep, 1);
  lonely[6] = "tcp://127.0.0.1:1";  // --requests: nobody answers
  lonely.insert(lonely.end(), {"--metrics", "127.0.0.1:0"});
  Process waiting(lonely, dir.path() / "lonely.log");
  const int lonely_port = logged_port(dir.path() / "lonely.log");
  ASSERT_GT(lonely_port, 0) << read_text(dir.path() / "lonely.log");
  const std::string not_ready = http_get(lonely_port, "/readyz");
  EXPECT_THAT(not_ready, ::testing::HasSubstr("503"));
  EXPECT_THAT(not_ready, ::testing::HasSubstr("not joined to the learner yet"));
  EXPECT_THAT(http_get(lonely_port, "/healthz"), ::testing::HasSubstr("200"));

  // A bad --metrics is refused by name.
  std::vector<std::string> bad = actor_args(ep, 2);
  bad.insert(bad.end(), {"--metrics", "127.0.0.1:notaport"});
  Process refused(bad, dir.path() / "bad.log");
  EXPECT_NE(refused.wait(10s), 0);
  EXPECT_THAT(read_text(dir.path() / "bad.log"),
              ::testing::HasSubstr("--metrics '127.0.0.1:notaport'"));
}

TEST(EvaluatorService, MetricsCountEvaluationsAndReadinessFollowsTheDiscovery) {
  TempDir dir("evaluator-metrics");
  const fs::path config = write_config(dir.path());
  const fs::path run = dir.path() / "run";
  Process learner(learner_args(config, run), dir.path() / "learner.log");
  const auto ep = wait_for_endpoints(run);
  Process actor(actor_args(ep, 0), dir.path() / "actor.log");
  Process evaluator({"evaluator", "--requests", ep.addresses.requests, "--metrics", "127.0.0.1:0"},
                    dir.path() / "evaluator.log");
  const int port = logged_port(dir.path() / "evaluator.log");
  ASSERT_GT(port, 0) << read_text(dir.path() / "evaluator.log");
  std::string metrics;
  for (int i = 0; i < 1200; ++i) {
    metrics = http_get(port, "/metrics");
    if (series(metrics, "freefloat_evaluator_evaluations_total") >= 1) break;
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_GE(series(metrics, "freefloat_evaluator_evaluations_total"), 1.0)
      << metrics << read_text(dir.path() / "evaluator.log");
  EXPECT_GT(series(metrics, "freefloat_evaluator_policy_version"), 0.0) << metrics;
  EXPECT_GE(series(metrics, "freefloat_evaluator_success_ratio"), 0.0) << metrics;
  EXPECT_GE(series(metrics, "freefloat_evaluator_evaluation_seconds"), 0.0) << metrics;
  EXPECT_THAT(http_get(port, "/readyz"), ::testing::HasSubstr("200"));
  EXPECT_THAT(http_get(port, "/healthz"), ::testing::HasSubstr("200"));

  Process lonely({"evaluator", "--requests", "tcp://127.0.0.1:1", "--metrics", "127.0.0.1:0"},
                 dir.path() / "lonely.log");
  const int lonely_port = logged_port(dir.path() / "lonely.log");
  ASSERT_GT(lonely_port, 0) << read_text(dir.path() / "lonely.log");
  EXPECT_THAT(http_get(lonely_port, "/readyz"),
              ::testing::HasSubstr("the run is not discovered yet"));
}

}  // namespace
