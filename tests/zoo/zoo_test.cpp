// The policy zoo (policies/zoo.yaml, policies/README.md): every shipped
// snapshot still succeeds on a short seeded suite within 10 points of its
// documented rate, so a change to the environment cannot silently break them.
#include "freefloat/common/config.hpp"
#include "freefloat/envs/scenario.hpp"
#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/policy/policy.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/training/train_config.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>

namespace freefloat {
namespace {

namespace fs = std::filesystem;

const fs::path kZoo = fs::path(FREEFLOAT_SOURCE_DIR) / "policies";

struct Entry {
  std::string name, snapshot, config;
  int episodes = 0;
  std::uint64_t seed = 0;
  double success_pct = 0.0;
};

std::vector<Entry> entries() {
  const common::ConfigMap zoo = common::ConfigMap::parse_file((kZoo / "zoo.yaml").string());
  std::vector<Entry> out;
  for (const common::ConfigMap& p : zoo.list("policies")) {
    Entry e;
    e.name = p.required_string("name");
    e.snapshot = p.required_string("snapshot");
    e.config = p.required_string("config");
    const common::ConfigMap suite = p.child("suite");
    e.episodes = static_cast<int>(suite.required_integer("episodes", {1, 1000}));
    e.seed = static_cast<std::uint64_t>(suite.required_integer("seed", {0, 1e15}));
    suite.finish();
    e.success_pct = p.required_number("success_pct", {0.0, 100.0});
    p.string("measured", "");  // the command and machine, for humans
    p.finish();
    out.push_back(e);
  }
  zoo.finish();
  return out;
}

TEST(Zoo, TheManifestListsEveryShippedSnapshotOnce) {
  const auto zoo = entries();
  ASSERT_FALSE(zoo.empty());
  std::set<std::string> listed, names;
  for (const Entry& e : zoo) {
    EXPECT_TRUE(names.insert(e.name).second) << "duplicate name " << e.name;
    listed.insert(fs::path(e.snapshot).lexically_normal().string());
    EXPECT_TRUE(fs::exists(kZoo / e.config)) << e.config;
  }
  std::set<std::string> shipped;
  for (const auto& f : fs::recursive_directory_iterator(kZoo)) {
    if (f.path().extension() == ".pb") {
      shipped.insert(fs::relative(f.path(), kZoo).lexically_normal().string());
    }
  }
  EXPECT_EQ(shipped, listed);
}

TEST(Zoo, EverySnapshotStillSucceedsWithinTenPointsOfItsDocumentedRate) {
  for (const Entry& e : entries()) {
    SCOPED_TRACE(e.name);
    const training::TrainConfig config = training::load_train_config((kZoo / e.config).string());
    const policy::Policy policy(policy::load_snapshot((kZoo / e.snapshot).string()));
    evaluator::SuiteOptions suite;
    suite.episodes = e.episodes;
    suite.seed = e.seed;
    const evaluator::EvalSummary s =
        evaluator::evaluate(policy, envs::evaluation_scenario(config.scenario), suite);
    std::printf("%s: %.1f %% on %d episodes (documented %.1f %%)\n", e.name.c_str(),
                100.0 * s.success_rate, e.episodes, e.success_pct);
    EXPECT_GE(100.0 * s.success_rate, e.success_pct - 10.0);
  }
}

}  // namespace
}  // namespace freefloat
