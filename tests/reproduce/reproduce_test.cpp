#include "freefloat/reproduce/reproduce.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/training/train_config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <set>
#include <sstream>

namespace freefloat::reproduce {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::vector<std::string> names(const std::vector<CaseInfo>& cases) {
  std::vector<std::string> out;
  for (const auto& c : cases) out.push_back(c.name);
  return out;
}

TEST(Reproduce, GroupsSelectTheDissertationsTables) {
  EXPECT_EQ(select_cases({"table5.5"}).size(), 4u);  // §5.3 cases 1-4
  EXPECT_EQ(select_cases({"s5.4"}).size(), 3u);
  EXPECT_EQ(select_cases({"s6.2"}).size(), 2u);
  EXPECT_EQ(select_cases({"table6.7"}).size(), 9u);
  EXPECT_EQ(select_cases({"all"}).size(), 18u);
  // Table order, no duplicates, comma lists accepted.
  EXPECT_THAT(names(select_cases({"s6.2.1-random-target,s5.3.1-reach", "s5.3.1-reach"})),
              ::testing::ElementsAre("s5.3.1-reach", "s6.2.1-random-target"));
  try {
    select_cases({"s9.9-nothing"});
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown reproduction case 's9.9-nothing'"));
    EXPECT_THAT(e.what(), HasSubstr("table6.7"));
  }
  EXPECT_THROW(select_cases({}), std::invalid_argument);
}

TEST(Reproduce, AConfigFileIsACaseOfItsOwnAfterTheBuiltInOnes) {
  const fs::path dir =
      fs::temp_directory_path() / ("freefloat-case-file-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "my-reach.yaml";
  common::write_file_atomically(file.string(), "scenario: reach3\n");
  const auto cases = select_cases({file.string() + ",s5.3.1-reach", file.string()});
  ASSERT_EQ(cases.size(), 2u);  // no duplicate of the file
  EXPECT_EQ(cases[0].name, "s5.3.1-reach");
  EXPECT_TRUE(cases[0].config_file.empty());
  EXPECT_EQ(cases[1].name, "my-reach");
  EXPECT_EQ(cases[1].config_file, file.string());
  EXPECT_LT(cases[1].reference.success, 0);  // no dissertation figures for it
  try {
    select_cases({(dir / "missing.yaml").string()});
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.yaml' not found"));
  }
  fs::remove_all(dir);
}

TEST(Reproduce, ReferenceFiguresAreTheSpecs) {
  const auto cases = reproduction_cases();
  const auto find = [&](const std::string& n) {
    for (const auto& c : cases) {
      if (c.name == n) return c.reference;
    }
    ADD_FAILURE() << n;
    return Reference{};
  };
  // spec §6, Table 6.7 and §6.2.1.
  EXPECT_EQ(find("s6.3.1-random-joints").success, 94);
  EXPECT_EQ(find("s6.3.1-random-joints").capture_avoid, 40);
  EXPECT_EQ(find("s6.3.2-random-joints-obstacle-noisy").success, 100);
  EXPECT_EQ(find("s6.3.3-random-all-noisy").capture_avoid, 60);
  EXPECT_EQ(find("s6.2.1-random-target").success, 72);
  EXPECT_EQ(find("s6.2.2-random-target-orientation").success, 71);
  EXPECT_EQ(find("s5.3.4-reach-noisy").cpu_seconds, 103510);  // Table 5.5
  EXPECT_EQ(find("s5.3.3-reach-heavy-coupling").min_d, 0.0192);
}

TEST(Reproduce, EveryCaseHasAConfigFileThatParsesToItsScenario) {
  const fs::path dir = fs::path(FREEFLOAT_SOURCE_DIR) / "configs" / "reproduce";
  std::set<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".yaml") files.insert(e.path().stem().string());
  }
  std::set<std::string> expected;
  for (const auto& c : reproduction_cases()) expected.insert(c.name);
  EXPECT_EQ(files, expected);
  for (const auto& c : reproduction_cases()) {
    const auto cfg = training::load_train_config((dir / (c.name + ".yaml")).string());
    const bool noisy = c.name.find("noisy") != std::string::npos;
    // The velocity term -p_j * sum dq^2: the "velocity penalty" and "noisy"
    // variants, §5.3.3, and every §6.2 case (eq. 6.1); 0 in the "no velocity
    // penalty" column of Table 6.7 and the plain §5.3.1 / §5.4.1 cases.
    const bool vc = c.name.find("velocity-penalty") != std::string::npos || noisy ||
                    c.name == "s5.3.3-reach-heavy-coupling" || c.name.rfind("s6.2.", 0) == 0;
    EXPECT_EQ(cfg.scenario.noise.kind != envs::NoiseKind::kNone, noisy) << c.name;
    EXPECT_EQ(cfg.scenario.reward.p_j, vc ? 0.005 : 0.0) << c.name;  // spec §4 table
    EXPECT_GT(cfg.max_env_steps, 0) << c.name;
  }
  EXPECT_EQ(training::load_train_config((dir / "s5.3.3-reach-heavy-coupling.yaml").string())
                .scenario.model,
            "ffsm6-heavy-coupling");
  EXPECT_EQ(training::load_train_config((dir / "s6.3.3-random-all.yaml").string()).scenario.name,
            "random-all");
}

TEST(Reproduce, TheLearningAidsOverlayKeepsEveryCasesVariantAndAddsItsSettings) {
  const auto [source, overlay] = resolve_overlay("learning-aids");
  EXPECT_EQ(source, "configs/reproduce/overlays/learning-aids.yaml");
  EXPECT_THAT(overlay_names(), ::testing::Contains("learning-aids"));
  const fs::path dir = fs::path(FREEFLOAT_SOURCE_DIR) / "configs" / "reproduce";
  for (const auto& c : reproduction_cases()) {
    const std::string case_text = common::read_file((dir / (c.name + ".yaml")).string());
    const auto plain = training::parse_train_config(case_text, c.name);
    const auto aided = training::parse_train_config(
        common::merge_yaml(case_text, c.name, overlay, source), c.name + " + overlay");
    // The case's own scenario, variant and seed stay.
    EXPECT_EQ(aided.scenario.name, plain.scenario.name) << c.name;
    EXPECT_EQ(aided.scenario.model, plain.scenario.model) << c.name;
    EXPECT_EQ(aided.scenario.reward.p_j, plain.scenario.reward.p_j) << c.name;
    EXPECT_EQ(aided.scenario.noise.kind, plain.scenario.noise.kind) << c.name;
    EXPECT_EQ(aided.seed, plain.seed) << c.name;
    EXPECT_EQ(aided.max_env_steps, plain.max_env_steps) << c.name;
    // ... and gain the overlay's: shaping x10, rate feedback on six joints.
    EXPECT_DOUBLE_EQ(aided.scenario.reward.k_d, 1.0) << c.name;
    EXPECT_DOUBLE_EQ(aided.scenario.reward.k_theta, 0.01) << c.name;
    EXPECT_EQ(aided.learner.joint_rate_feedback.size(), 6u) << c.name;
    EXPECT_DOUBLE_EQ(aided.scenario.training_starts.toward_target, 0.5) << c.name;
    EXPECT_EQ(aided.learner.n_step, 3) << c.name;
    EXPECT_NE(training::config_hash(aided), training::config_hash(plain)) << c.name;
  }
  EXPECT_THAT([] { resolve_overlay("no-such-overlay"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("no such built-in overlay (built-in: baseline, decision-interval-wide, "
                            "decision-interval, learning-aids")));
  EXPECT_THAT([] { resolve_overlay("/nonexistent/overlay.yaml"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("no such file")));
}

// The decision-interval overlay is learning-aids with decisions held for 4
// control steps, and every case still parses with it, keeping its variant.
TEST(Reproduce, TheDecisionIntervalOverlayHoldsDecisionsOnEveryCase) {
  const auto [source, overlay] = resolve_overlay("decision-interval");
  EXPECT_EQ(source, "configs/reproduce/overlays/decision-interval.yaml");
  const auto [aids_source, aids] = resolve_overlay("learning-aids");
  const fs::path dir = fs::path(FREEFLOAT_SOURCE_DIR) / "configs" / "reproduce";
  for (const auto& c : reproduction_cases()) {
    SCOPED_TRACE(c.name);
    const std::string case_text = common::read_file((dir / (c.name + ".yaml")).string());
    const auto plain = training::parse_train_config(case_text, c.name);
    const auto held = training::parse_train_config(
        common::merge_yaml(case_text, c.name, overlay, source), c.name + " + overlay");
    const auto aided = training::parse_train_config(
        common::merge_yaml(case_text, c.name, aids, aids_source), c.name + " + aids");
    EXPECT_EQ(held.scenario.name, plain.scenario.name);
    EXPECT_EQ(held.scenario.reward.p_j, plain.scenario.reward.p_j);
    EXPECT_EQ(held.scenario.noise.kind, plain.scenario.noise.kind);
    EXPECT_EQ(held.learner.decision_interval, 4);
    EXPECT_EQ(held.collector.decision_interval, 4);
    EXPECT_EQ(held.max_env_steps, 0);  // the minutes budget ends the run
    EXPECT_DOUBLE_EQ(held.updates_per_env_step, 0.03125);
    // Everything else as learning-aids.
    EXPECT_EQ(held.learner.joint_rate_feedback, aided.learner.joint_rate_feedback);
    EXPECT_EQ(held.learner.n_step, aided.learner.n_step);
    EXPECT_DOUBLE_EQ(held.learner.policy_average_tau, aided.learner.policy_average_tau);
    EXPECT_DOUBLE_EQ(held.scenario.reward.k_d, aided.scenario.reward.k_d);
  }
}

// The wide overlay is the decision-interval one with (256, 256) networks,
// nothing else.
TEST(Reproduce, TheWideOverlayIsTheDecisionIntervalOneWithWiderNetworks) {
  const auto [source, wide] = resolve_overlay("decision-interval-wide");
  EXPECT_EQ(source, "configs/reproduce/overlays/decision-interval-wide.yaml");
  const auto [held_source, held] = resolve_overlay("decision-interval");
  const fs::path dir = fs::path(FREEFLOAT_SOURCE_DIR) / "configs" / "reproduce";
  for (const auto& c : reproduction_cases()) {
    SCOPED_TRACE(c.name);
    const std::string case_text = common::read_file((dir / (c.name + ".yaml")).string());
    auto a = training::parse_train_config(common::merge_yaml(case_text, c.name, wide, source),
                                          c.name + " + wide");
    const auto b = training::parse_train_config(
        common::merge_yaml(case_text, c.name, held, held_source), c.name + " + held");
    EXPECT_EQ(a.learner.hidden, (std::vector<int>{256, 256}));
    EXPECT_EQ(b.learner.hidden, (std::vector<int>{128, 128}));
    a.learner.hidden = b.learner.hidden;
    a.source = b.source;
    EXPECT_EQ(training::to_yaml(a), training::to_yaml(b));
  }
}

// The baseline overlay is the dissertation's method on every case: DDPG as
// spec §6 gives it, OU noise of sigma 0.3 N·m and attraction 0.15 1/s stepped
// every control step, and the case's own plain reward.
TEST(Reproduce, TheBaselineOverlayIsTheDissertationsDdpgOnEveryCase) {
  const auto [source, overlay] = resolve_overlay("baseline");
  EXPECT_EQ(source, "configs/reproduce/overlays/baseline.yaml");
  const fs::path dir = fs::path(FREEFLOAT_SOURCE_DIR) / "configs" / "reproduce";
  for (const auto& c : reproduction_cases()) {
    SCOPED_TRACE(c.name);
    const std::string case_text = common::read_file((dir / (c.name + ".yaml")).string());
    const auto plain = training::parse_train_config(case_text, c.name);
    const auto base = training::parse_train_config(
        common::merge_yaml(case_text, c.name, overlay, source), c.name + " + baseline");
    const auto& l = base.learner;
    EXPECT_EQ(l.algorithm, learner::Algorithm::kDdpg);
    EXPECT_EQ(l.hidden, (std::vector<int>{400, 300}));
    EXPECT_EQ(l.actor_lr, 1e-3);
    EXPECT_EQ(l.critic_lr, 1e-3);
    EXPECT_EQ(l.tau, 1e-3);
    EXPECT_EQ(l.gamma, 0.99);
    EXPECT_EQ(l.batch_size, 128);
    EXPECT_EQ(l.replay_capacity, 50000);
    EXPECT_EQ(l.n_step, 1);
    EXPECT_FALSE(l.normalize_observations);
    EXPECT_FALSE(l.prioritized_replay);
    EXPECT_TRUE(l.joint_rate_feedback.empty());
    EXPECT_EQ(base.updates_per_env_step, 1.0);
    EXPECT_EQ(base.learning_starts, 128);
    EXPECT_EQ(base.collector.random_steps, 0);
    // OU in torque units: sigma * scale * limit = 0.3 N·m on every joint.
    EXPECT_EQ(l.noise, learner::NoiseKind::kOrnsteinUhlenbeck);
    EXPECT_EQ(l.ou_theta, 0.15);
    EXPECT_EQ(l.ou_dt, 0.025);  // the process's step in seconds, as theta's unit
    const auto limits = envs::scenario_model(base.scenario).torque_limits();
    ASSERT_EQ(l.action_noise_scale.size(), static_cast<std::size_t>(limits.size()));
    for (Eigen::Index j = 0; j < limits.size(); ++j) {
      EXPECT_NEAR(l.noise_sigma * l.action_noise_scale[static_cast<std::size_t>(j)] * limits[j],
                  0.3, 1e-12)
          << "joint " << j + 1;
    }
    // The case's own task: scenario, variant, plain reward, seed, budget.
    EXPECT_EQ(base.scenario.name, plain.scenario.name);
    EXPECT_EQ(base.scenario.model, plain.scenario.model);
    EXPECT_EQ(base.scenario.reward.k_d, plain.scenario.reward.k_d);
    EXPECT_EQ(base.scenario.reward.k_theta, plain.scenario.reward.k_theta);
    EXPECT_EQ(base.scenario.reward.p_j, plain.scenario.reward.p_j);
    EXPECT_EQ(base.scenario.noise.kind, plain.scenario.noise.kind);
    EXPECT_FALSE(base.scenario.training_starts.enabled());
    EXPECT_FALSE(base.scenario.observation.joint_sincos);
    EXPECT_EQ(base.seed, plain.seed);
    EXPECT_EQ(base.max_env_steps, plain.max_env_steps);
  }
  EXPECT_THAT(overlay_names(), ::testing::Contains("baseline"));
}

TEST(Reproduce, AnOverlaidRunWritesTheMergedConfigsAndNamesTheOverlayInTheTable) {
  const fs::path root =
      fs::temp_directory_path() / ("freefloat-reproduce-overlay-" + std::to_string(::getpid()));
  fs::remove_all(root);
  ReproduceOptions o;
  o.cases = {"s5.3.2-reach-velocity-penalty"};
  o.budget_minutes = 0.01;
  o.run_root = root.string();
  o.binary = "/bin/false";
  o.overlay = "learning-aids";
  std::ostringstream log;
  o.log = &log;
  ASSERT_EQ(run_reproduction(o).size(), 1u);
  const std::string written =
      common::read_file((root / "s5.3.2-reach-velocity-penalty.yaml").string());
  EXPECT_THAT(written, HasSubstr("# configs/reproduce/s5.3.2-reach-velocity-penalty.yaml with "
                                 "configs/reproduce/overlays/learning-aids.yaml laid over it"));
  const auto cfg = training::parse_train_config(written, "written");
  EXPECT_DOUBLE_EQ(cfg.scenario.reward.p_j, 0.005);
  EXPECT_DOUBLE_EQ(cfg.scenario.reward.k_d, 1.0);
  EXPECT_THAT(
      common::read_file((root / "results.md").string()),
      HasSubstr("with the overlay configs/reproduce/overlays/learning-aids.yaml laid over"));
  const auto j = nlohmann::json::parse(common::read_file((root / "results.json").string()));
  EXPECT_EQ(j["overlay"], "configs/reproduce/overlays/learning-aids.yaml");
  // An overlay that breaks the configs fails each case before training starts.
  const fs::path bad = root / "bad-overlay.yaml";
  common::write_file_atomically(bad.string(), "learner: {tua: 0.1}\n");
  o.overlay = bad.string();
  const auto failed = run_reproduction(o);
  EXPECT_THAT(failed[0].error, HasSubstr("tua"));
  fs::remove_all(root);
}

// Without --overlay each case trains with its own measured method; "none"
// trains the configs as they are; any other overlay replaces every method.
TEST(Reproduce, EachCaseTrainsWithItsOwnMethodUnlessAnOverlayIsGiven) {
  for (const auto& c : reproduction_cases()) {
    EXPECT_THAT(overlay_names(), ::testing::Contains(c.method)) << c.name;
    EXPECT_EQ(overlay_for(c, ""), c.method);
    EXPECT_EQ(overlay_for(c, kNoOverlay), "");
    EXPECT_EQ(overlay_for(c, "baseline"), "baseline");
  }
  const fs::path root =
      fs::temp_directory_path() / ("freefloat-reproduce-method-" + std::to_string(::getpid()));
  fs::remove_all(root);
  ReproduceOptions o;
  o.cases = {"s5.3.1-reach", "s6.3.1-random-joints", "s6.2.1-random-target"};
  o.budget_minutes = 0.01;
  o.run_root = root.string();
  o.binary = "/bin/false";
  std::ostringstream log;
  o.log = &log;
  const auto outcomes = run_reproduction(o);
  ASSERT_EQ(outcomes.size(), 3u);
  EXPECT_EQ(outcomes[0].overlay, "configs/reproduce/overlays/learning-aids.yaml");
  EXPECT_EQ(outcomes[1].overlay, "configs/reproduce/overlays/decision-interval-wide.yaml");
  EXPECT_EQ(outcomes[2].overlay, "configs/reproduce/overlays/decision-interval.yaml");
  const auto wide = training::parse_train_config(
      common::read_file((root / "s6.2.1-random-target.yaml").string()), "written");
  EXPECT_EQ(wide.learner.decision_interval, 4);
  EXPECT_EQ(wide.learner.hidden, (std::vector<int>{256, 256}));
  const std::string md = common::read_file((root / "results.md").string());
  EXPECT_THAT(md, HasSubstr("| s6.3.1-random-joints | §6.3.1 | decision-interval | failed:"));
  EXPECT_THAT(md, HasSubstr("with the overlay of the method column laid over each"));
  EXPECT_THAT(log.str(), HasSubstr("random target positions), decision-interval-wide: training"));
  auto j = nlohmann::json::parse(common::read_file((root / "results.json").string()));
  EXPECT_TRUE(j["overlay"].is_null());  // the rows differ
  EXPECT_EQ(j["cases"][2]["overlay"], "configs/reproduce/overlays/decision-interval.yaml");

  o.overlay = kNoOverlay;
  const auto plain = run_reproduction(o);
  for (const auto& c : plain) EXPECT_EQ(c.overlay, "") << c.info.name;
  const auto as_is = training::parse_train_config(
      common::read_file((root / "s6.2.1-random-target.yaml").string()), "written");
  EXPECT_EQ(as_is.learner.decision_interval, 1);
  EXPECT_THAT(common::read_file((root / "results.md").string()),
              HasSubstr("as they are (the spec's settings)"));
  EXPECT_THAT(common::read_file((root / "results.md").string()),
              HasSubstr("| s5.3.1-reach | §5.3.1 | none | failed:"));
  fs::remove_all(root);
}

TEST(Reproduce, AFailingTrainingIsARowWithItsErrorAndTheTableIsStillWritten) {
  const fs::path root =
      fs::temp_directory_path() / ("freefloat-reproduce-" + std::to_string(::getpid()));
  fs::remove_all(root);
  ReproduceOptions o;
  o.cases = {"all"};
  o.budget_minutes = 0.01;
  o.run_root = root.string();
  o.binary = "/bin/false";  // stands in for a training run that fails
  std::ostringstream log;
  o.log = &log;
  const auto outcomes = run_reproduction(o);
  ASSERT_EQ(outcomes.size(), 18u);
  for (const auto& c : outcomes) {
    EXPECT_FALSE(c.ok);
    EXPECT_THAT(c.error, HasSubstr("ended with exit code 1"));
    // The embedded config was written for the run.
    EXPECT_TRUE(fs::exists(root / (c.info.name + ".yaml"))) << c.info.name;
  }
  const std::string md = common::read_file((root / "results.md").string());
  EXPECT_THAT(md,
              HasSubstr("| s6.3.3-random-all-noisy | §6.3.3 | decision-interval-wide | failed:"));
  EXPECT_THAT(md, HasSubstr("| 75 | 60 |"));  // Table 6.7 row 9 beside it
  const auto j = nlohmann::json::parse(common::read_file((root / "results.json").string()));
  EXPECT_EQ(j["cases"].size(), 18u);
  EXPECT_EQ(j["cases"][0]["dissertation"]["episodes"], 2869);
  EXPECT_TRUE(j["cases"][0]["ours"]["best_snapshot"].is_null());  // no run, no best
  EXPECT_THAT(md, HasSubstr("scored on a fresh suite of as many episodes, seed 424242"));
  EXPECT_THAT(log.str(), HasSubstr("[reproduce] 18/18 s6.3.3-random-all-noisy"));
  fs::remove_all(root);
}

TEST(Reproduce, BadOptionsAreRefused) {
  ReproduceOptions o;
  o.cases = {"s5.3.1-reach"};
  o.budget_minutes = 0;
  EXPECT_THROW(run_reproduction(o), std::invalid_argument);
  o.budget_minutes = 1;
  o.eval_episodes = 0;
  EXPECT_THROW(run_reproduction(o), std::invalid_argument);
  o.eval_episodes = 10;
  o.configs_dir = "/nonexistent-freefloat-configs";
  o.binary = "/bin/false";
  o.run_root =
      (fs::temp_directory_path() / ("freefloat-reproduce-bad-" + std::to_string(::getpid())))
          .string();
  std::ostringstream log;
  o.log = &log;
  const auto outcomes = run_reproduction(o);
  ASSERT_EQ(outcomes.size(), 1u);
  EXPECT_THAT(outcomes[0].error,
              HasSubstr("/nonexistent-freefloat-configs/s5.3.1-reach.yaml not found"));
  // Scoring the best snapshot on the suite it was picked on is refused
  // before anything trains.
  o.configs_dir.clear();
  o.best_eval_seed = 1000;  // the cases' evaluation.seed
  const auto same_seed = run_reproduction(o);
  EXPECT_THAT(same_seed[0].error,
              HasSubstr("--best-eval-seed 1000 is this case's own evaluation seed"));
  EXPECT_LT(same_seed[0].wall_seconds, 5.0);
  fs::remove_all(o.run_root);
}

}  // namespace
}  // namespace freefloat::reproduce
