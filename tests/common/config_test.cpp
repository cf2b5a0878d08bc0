#include "freefloat/common/config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace freefloat::common {
namespace {

using ::testing::HasSubstr;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigMap, ReadsTypedValuesAndDefaults) {
  const ConfigMap map =
      ConfigMap::parse("a: 1.5\nn: 3\nflag: true\nname: x\nv: [1, 2, 3]\n", "t.yaml");
  EXPECT_DOUBLE_EQ(map.number("a", 0.0), 1.5);
  EXPECT_EQ(map.integer("n", 0), 3);
  EXPECT_TRUE(map.boolean("flag", false));
  EXPECT_EQ(map.string("name", ""), "x");
  EXPECT_EQ(map.vector("v", 3, Eigen::VectorXd::Zero(3)), Eigen::Vector3d(1, 2, 3));
  EXPECT_DOUBLE_EQ(map.number("missing", 7.0), 7.0);
  EXPECT_NO_THROW(map.finish());
}

TEST(ConfigMap, OutOfRangeNamesKeyValueRangeAndLine) {
  const ConfigMap map = ConfigMap::parse("reward:\n  k_d: -2\n", "case.yaml");
  const std::string msg =
      error_of([&] { map.child("reward").number("k_d", 0.1, Range::at_least(0)); });
  EXPECT_THAT(msg, HasSubstr("case.yaml"));
  EXPECT_THAT(msg, HasSubstr("reward.k_d"));
  EXPECT_THAT(msg, HasSubstr("-2"));
  EXPECT_THAT(msg, HasSubstr(">= 0"));
  EXPECT_THAT(msg, HasSubstr("line 2"));
}

TEST(ConfigMap, UnknownKeysAreRejected) {
  const ConfigMap map = ConfigMap::parse("k_d: 1\nk_dd: 2\n", "x.yaml");
  map.number("k_d", 0.0);
  const std::string msg = error_of([&] { map.finish(); });
  EXPECT_THAT(msg, HasSubstr("unknown key 'k_dd'"));
  EXPECT_THAT(msg, HasSubstr("k_d"));
}

TEST(ConfigMap, WrongTypesAreClearErrors) {
  const ConfigMap map =
      ConfigMap::parse("a: abc\nb: 1.5\nc: [1, 2]\nd: maybe\ne: .nan\n", "x.yaml");
  EXPECT_THAT(error_of([&] { map.number("a", 0); }), HasSubstr("expected a number, got 'abc'"));
  EXPECT_THAT(error_of([&] { map.integer("b", 0); }), HasSubstr("whole number"));
  EXPECT_THAT(error_of([&] { map.vector("c", 3, Eigen::VectorXd::Zero(3)); }),
              HasSubstr("list of 3"));
  EXPECT_THAT(error_of([&] { map.boolean("d", false); }), HasSubstr("true or false"));
  EXPECT_THAT(error_of([&] { map.number("e", 0); }), HasSubstr("finite"));
  EXPECT_THAT(error_of([&] { map.required_number("zz"); }), HasSubstr("required key is missing"));
  EXPECT_THAT(error_of([&] { map.choice("a", "x", {"x", "y"}); }), HasSubstr("not one of: x, y"));
}

TEST(ConfigMap, BadYamlAndMissingFile) {
  EXPECT_THAT(error_of([] { ConfigMap::parse("a: [1, 2", "bad.yaml"); }),
              HasSubstr("not valid YAML"));
  EXPECT_THAT(error_of([] { ConfigMap::parse("- 1\n- 2\n", "list.yaml"); }), HasSubstr("mapping"));
  EXPECT_THAT(error_of([] { ConfigMap::parse_file("/nonexistent/x.yaml"); }),
              HasSubstr("cannot open"));
}

TEST(ConfigMap, ListsOfSections) {
  const ConfigMap map = ConfigMap::parse("links:\n  - {mass: 1}\n  - {mass: -1}\n", "m.yaml");
  const auto links = map.list("links");
  ASSERT_EQ(links.size(), 2u);
  EXPECT_DOUBLE_EQ(links[0].number("mass", 0, Range::positive()), 1.0);
  EXPECT_THAT(error_of([&] { links[1].number("mass", 0, Range::positive()); }),
              HasSubstr("links[1].mass"));
}

TEST(MergeYaml, NestedMappingsMergeAndEverythingElseIsReplaced) {
  const std::string merged = merge_yaml(
      "seed: 1\nlearner: {hidden: [128, 128], tau: 0.005}\n"
      "scenario_overrides: {reward: {p_j: 0.005}, observation: {noise: gaussian}}\n",
      "case.yaml",
      "learner: {hidden: [64], n_step: 3}\nscenario_overrides: {reward: {k_d: 1.0}}\nenvs: 4\n",
      "overlay.yaml");
  const ConfigMap m = ConfigMap::parse(merged, "merged");
  EXPECT_EQ(m.integer("seed", 0), 1);
  EXPECT_EQ(m.integer("envs", 0), 4);
  const ConfigMap learner = m.child("learner");
  EXPECT_EQ(learner.numbers("hidden"), std::vector<double>{64});  // lists are replaced, not joined
  EXPECT_DOUBLE_EQ(learner.number("tau", 0), 0.005);
  EXPECT_EQ(learner.integer("n_step", 0), 3);
  const ConfigMap reward = m.child("scenario_overrides").child("reward");
  EXPECT_DOUBLE_EQ(reward.number("p_j", 0), 0.005);  // the case's cell survives
  EXPECT_DOUBLE_EQ(reward.number("k_d", 0), 1.0);
  EXPECT_EQ(m.child("scenario_overrides").child("observation").string("noise", ""), "gaussian");
  // A mapping over a scalar replaces it; an empty overlay changes nothing.
  EXPECT_EQ(ConfigMap::parse(merge_yaml("a: 1\n", "b", "a: {x: 2}\n", "o"), "m")
                .child("a")
                .integer("x", 0),
            2);
  EXPECT_EQ(ConfigMap::parse(merge_yaml("a: 1\n", "b", "", "o"), "m").integer("a", 0), 1);
}

TEST(MergeYaml, BrokenInputsNameTheirSource) {
  EXPECT_THAT(error_of([] { merge_yaml("a: 1\n", "case.yaml", "a: [1, 2", "overlay.yaml"); }),
              HasSubstr("overlay.yaml: not valid YAML"));
  EXPECT_THAT(error_of([] { merge_yaml("- 1\n", "case.yaml", "a: 1\n", "overlay.yaml"); }),
              HasSubstr("case.yaml: expected a mapping"));
  EXPECT_THAT(
      error_of([] { merge_yaml("a: 1\n", "case.yaml", "? [1, 2]\n: 3\n", "overlay.yaml"); }),
      HasSubstr("overlay.yaml: cannot be laid over case.yaml"));
}

}  // namespace
}  // namespace freefloat::common
