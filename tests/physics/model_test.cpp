// Model descriptions: the built-ins match spec §2, invalid descriptions are
// refused with a message naming the file, key, value and allowed range.
#include "freefloat/envs/model.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/envs/physics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace freefloat::envs {
namespace {

using ::testing::HasSubstr;

TEST(Model, BuiltinNamesAreTheSpecModels) {
  EXPECT_THAT(builtin_model_names(), ::testing::UnorderedElementsAre(
                                         "ffsm3", "ffsm6", "ffsm6-heavy-coupling",
                                         "ffsm6-roll-wrist", "ffsm6-heavy-coupling-roll-wrist"));
}

TEST(Model, Ffsm6MatchesSpec21) {
  const ModelDescription m = load_model("ffsm6");
  EXPECT_EQ(m.name, "ffsm6");
  EXPECT_EQ(m.joint_count(), 6);
  ASSERT_EQ(m.links.size(), 6u);
  EXPECT_DOUBLE_EQ(m.base.mass, 1700.0);
  EXPECT_DOUBLE_EQ(m.base.size, 0.75);
  EXPECT_DOUBLE_EQ(m.base.inertia.x(), 1434.0);
  EXPECT_FALSE(m.base.fixed);
  EXPECT_DOUBLE_EQ(m.arm_mass(), 125.0);
  EXPECT_NEAR(m.arm_mass() / m.base.mass, 0.0735, 5e-5);
  EXPECT_NEAR(m.home_ee_position().z(), 2.725, 1e-12);
  const double lengths[] = {0.25, 0.20, 0.75, 0.20, 0.75, 0.20};
  const double masses[] = {5, 5, 50, 10, 50, 5};
  const double ixx[] = {0.0292, 0.0292, 26.1, 0.215, 26.1, 0.0292};
  const double izz[] = {0.0063, 0.0063, 0.0625, 0.0125, 0.0625, 0.0063};
  // Yaw, shoulder and elbow pitch, forearm roll, two wrist pitches (spec §2.1).
  const Eigen::Vector3d axes[] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(),
                                  Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(),
                                  Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitY()};
  for (int i = 0; i < 6; ++i) {
    SCOPED_TRACE(i);
    EXPECT_DOUBLE_EQ(m.links[i].length, lengths[i]);
    EXPECT_DOUBLE_EQ(m.links[i].mass, masses[i]);
    EXPECT_DOUBLE_EQ(m.links[i].inertia.x(), ixx[i]);
    EXPECT_DOUBLE_EQ(m.links[i].inertia.y(), ixx[i]);
    EXPECT_DOUBLE_EQ(m.links[i].inertia.z(), izz[i]);
    EXPECT_TRUE(m.links[i].joint_axis.isApprox(axes[i]));
    EXPECT_EQ(m.links[i].joint_type, JointType::kRevolute);
  }
  JointVector limits(6);
  limits << 6, 6, 6, 3, 3, 3;  // spec §2.1: the §5.3 text, not Table 5.4
  EXPECT_EQ(m.torque_limits(), limits);
}

TEST(Model, HeavyCouplingMatchesSpec21) {
  const ModelDescription m = load_model("ffsm6-heavy-coupling");
  EXPECT_DOUBLE_EQ(m.base.mass, 425.0);
  EXPECT_EQ(m.base.inertia, Eigen::Vector3d(358, 358, 434));
  EXPECT_DOUBLE_EQ(m.arm_mass(), 125.0);
  EXPECT_NEAR(m.arm_mass() / m.base.mass, 0.294, 5e-4);
  EXPECT_NEAR(m.home_ee_position().z(), 2.725, 1e-12);
}

// The heavy-coupling arm is ffsm6's, and each roll-wrist variant differs
// from its pitching twin in J6's axis alone.
TEST(Model, VariantsDifferOnlyWhereTheyShould) {
  const auto same_links = [](const ModelDescription& a, const ModelDescription& b, int skip_axis) {
    ASSERT_EQ(a.links.size(), b.links.size());
    for (std::size_t i = 0; i < a.links.size(); ++i) {
      SCOPED_TRACE(i);
      EXPECT_EQ(a.links[i].mass, b.links[i].mass);
      EXPECT_EQ(a.links[i].length, b.links[i].length);
      EXPECT_EQ(a.links[i].inertia, b.links[i].inertia);
      EXPECT_EQ(a.links[i].torque_limit, b.links[i].torque_limit);
      if (static_cast<int>(i) != skip_axis) {
        EXPECT_EQ(a.links[i].joint_axis, b.links[i].joint_axis);
      }
    }
  };
  const ModelDescription pitch = load_model("ffsm6"), heavy = load_model("ffsm6-heavy-coupling");
  const ModelDescription roll = load_model("ffsm6-roll-wrist");
  const ModelDescription heavy_roll = load_model("ffsm6-heavy-coupling-roll-wrist");
  same_links(pitch, heavy, -1);
  same_links(pitch, roll, 5);
  same_links(heavy, heavy_roll, 5);
  EXPECT_EQ(roll.links[5].joint_axis, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(heavy_roll.links[5].joint_axis, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(pitch.links[5].joint_axis, Eigen::Vector3d::UnitY());
  EXPECT_EQ(roll.base.mass, pitch.base.mass);
  EXPECT_EQ(heavy_roll.base.mass, heavy.base.mass);
  EXPECT_EQ(heavy_roll.base.inertia, heavy.base.inertia);
  EXPECT_EQ(roll.name, "ffsm6-roll-wrist");
  EXPECT_EQ(heavy_roll.name, "ffsm6-heavy-coupling-roll-wrist");
}

TEST(Model, Ffsm3MatchesSpec22) {
  const ModelDescription m = load_model("ffsm3");
  ASSERT_EQ(m.links.size(), 4u);
  EXPECT_EQ(m.joint_count(), 3);
  EXPECT_EQ(m.links[0].joint_type, JointType::kFixed);
  EXPECT_DOUBLE_EQ(m.base.mass, 100.0);
  EXPECT_DOUBLE_EQ(m.base.inertia.z(), 9.3);
  EXPECT_DOUBLE_EQ(m.arm_mass(), 30.0);
  EXPECT_NEAR(m.home_ee_position().z(), 2.325, 1e-12);
  EXPECT_EQ(m.torque_limits(), JointVector::Constant(3, 3.0));
  EXPECT_TRUE(m.links[1].joint_axis.isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(m.links[2].joint_axis.isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(with_fixed_base(m).base.fixed);
  EXPECT_FALSE(m.base.fixed);
}

TEST(Model, HomeForwardKinematicsPutsTheEeOnTheZAxis) {
  for (const auto& [name, z] : {std::pair{"ffsm6", 2.725}, {"ffsm3", 2.325}}) {
    SCOPED_TRACE(name);
    const ModelDescription m = load_model(name);
    ArmState s;
    forward_kinematics(m, Pose{}, JointVector::Zero(m.joint_count()), s);
    EXPECT_TRUE(s.ee.position.isApprox(Eigen::Vector3d(0, 0, z), 1e-12));
    EXPECT_TRUE(s.ee.orientation.isApprox(Eigen::Quaterniond::Identity()));
    EXPECT_EQ(s.link_count, static_cast<int>(m.links.size()));
    EXPECT_NEAR(s.link_proximal(2, 0), 0.375, 1e-12);
    EXPECT_NEAR(s.link_com(2, 0), 0.375 + 0.5 * m.links[0].length, 1e-12);
  }
}

TEST(Model, ForwardKinematicsOfABentArm) {
  // ffsm6 with J2 = 90°: everything above the J2 point (0,0,0.625) tilts
  // about +y, so the arm points along +x.
  const ModelDescription m = load_model("ffsm6");
  JointVector q = JointVector::Zero(6);
  q[1] = M_PI / 2;
  ArmState s;
  forward_kinematics(m, Pose{}, q, s);
  EXPECT_TRUE(s.ee.position.isApprox(Eigen::Vector3d(2.1, 0, 0.625), 1e-12))
      << s.ee.position.transpose();
  EXPECT_TRUE(s.ee.orientation.isApprox(
      Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY())), 1e-12));
}

TEST(Model, LoadsADescriptionFileByPath) {
  const std::string path = ::testing::TempDir() + "/my-arm.yaml";
  {
    std::ofstream out(path);
    out << "name: tiny\nbase: {mass: 10, size: 0.5, inertia: [1, 1, 1]}\nlinks:\n"
           "  - {mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.01], axis: [0, 0, 2], torque_limit: "
           "2}\n";
  }
  const ModelDescription m = load_model(path);
  EXPECT_EQ(m.name, "tiny");
  EXPECT_EQ(m.source, path);
  EXPECT_EQ(m.joint_count(), 1);
  EXPECT_EQ(m.links[0].joint_axis, Eigen::Vector3d::UnitZ());  // normalised
  EXPECT_DOUBLE_EQ(m.links[0].radius, 0.05);                   // documented default
}

struct BadCase {
  const char* what;
  std::string yaml;
  std::vector<std::string> expected;  // substrings of the message
};

std::string base_ok() { return "base: {mass: 10, size: 0.5, inertia: [1, 1, 1]}\n"; }
std::string link(const std::string& fields) { return "  - {" + fields + "}\n"; }
const std::string kLinkOk =
    "mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.01], axis: [0, 0, 1], torque_limit: 2";

class BadModel : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadModel, IsRefusedWithAnActionableMessage) {
  const BadCase& c = GetParam();
  try {
    parse_model(c.yaml, "bad.yaml");
    FAIL() << "accepted: " << c.what;
  } catch (const common::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_THAT(msg, HasSubstr("bad.yaml")) << msg;
    for (const auto& s : c.expected) EXPECT_THAT(msg, HasSubstr(s)) << c.what;
  }
}

std::string many_links(int n) {
  std::string out = "name: x\n" + base_ok() + "links:\n";
  for (int i = 0; i < n; ++i) out += link(kLinkOk);
  return out;
}

INSTANTIATE_TEST_SUITE_P(
    Model, BadModel,
    ::testing::Values(
        BadCase{"negative link mass",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: -1, length: 0.5, inertia: [0.1, 0.1, 0.01], axis: [0,0,1], "
                         "torque_limit: 2"),
                {"links[0].mass", "-1", "allowed"}},
        BadCase{"zero base mass",
                "name: x\nbase: {mass: 0, size: 0.5, inertia: [1, 1, 1]}\nlinks:\n" + link(kLinkOk),
                {"base.mass", "allowed"}},
        BadCase{"zero length",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: 1, length: 0, inertia: [0.1, 0.1, 0.01], axis: [0,0,1], "
                         "torque_limit: 2"),
                {"links[0].length", "allowed"}},
        BadCase{"triangle inequality",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.3], axis: [0,0,1], "
                         "torque_limit: 2"),
                {"links[0].inertia", "0.3", "sum of the other two"}},
        BadCase{"base inertia wrong length",
                "name: x\nbase: {mass: 1, size: 0.5, inertia: [1, 1]}\nlinks:\n" + link(kLinkOk),
                {"base.inertia", "3 numbers"}},
        BadCase{"zero axis",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.01], axis: [0,0,0], "
                         "torque_limit: 2"),
                {"links[0].axis", "normalised"}},
        BadCase{"zero torque limit",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.01], axis: [0,0,1], "
                         "torque_limit: 0"),
                {"links[0].torque_limit", "allowed"}},
        BadCase{"missing torque limit",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.01], axis: [0,0,1]"),
                {"links[0].torque_limit", "missing"}},
        BadCase{"torque limit on a fixed joint",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.01], joint: fixed, "
                         "torque_limit: 2") +
                    link(kLinkOk),
                {"links[0].torque_limit", "fixed joint"}},
        BadCase{"unknown joint type",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.01], joint: prismatic, axis: "
                         "[0,0,1], torque_limit: 2"),
                {"links[0].joint", "prismatic", "revolute, fixed"}},
        BadCase{"unknown key in a link",
                "name: x\n" + base_ok() + "links:\n" + link(kLinkOk + ", colour: red"),
                {"unknown key", "colour"}},
        BadCase{"unknown top-level key",
                "name: x\ngravity: 9.81\n" + base_ok() + "links:\n" + link(kLinkOk),
                {"unknown key", "gravity"}},
        BadCase{"no links", "name: x\n" + base_ok() + "links: []\n", {"links", "at least one"}},
        BadCase{"only fixed links",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: 1, length: 0.5, inertia: [0.1, 0.1, 0.01], joint: fixed"),
                {"links", "no revolute joint"}},
        BadCase{"too many links", many_links(kMaxLinks + 1), {"links", "at most 16"}},
        BadCase{"too many joints", many_links(kMaxJoints + 1), {"links", "at most 12"}},
        BadCase{"non-numeric mass",
                "name: x\n" + base_ok() + "links:\n" +
                    link("mass: heavy, length: 0.5, inertia: [0.1, 0.1, 0.01], axis: [0,0,1], "
                         "torque_limit: 2"),
                {"links[0].mass", "heavy"}},
        BadCase{"missing base", "name: x\nlinks:\n" + link(kLinkOk), {"base", "missing"}},
        BadCase{"missing name", base_ok() + "links:\n" + link(kLinkOk), {"name", "missing"}}),
    [](const ::testing::TestParamInfo<BadCase>& info) {
      std::string n = info.param.what;
      for (char& ch : n) {
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      }
      return n;
    });

TEST(Model, DefaultSubstepsPerModel) {
  // ffsm3 needs 12 substeps at the default preset for 0.02 rad (docs/physics.md §3).
  const ModelDescription m3 = load_model("ffsm3");
  EXPECT_EQ(m3.default_substeps, 12);
  EXPECT_EQ(PhysicsOptions::preset("default", m3).substeps, 12);
  EXPECT_EQ(PhysicsOptions::preset("fast", m3).substeps, PhysicsOptions::preset("fast").substeps);
  EXPECT_EQ(PhysicsOptions::preset("default", with_fixed_base(m3)).substeps, 12);
  // ffsm6's pitching wrist needs 10 (docs/physics.md §3); the roll wrist the preset's own.
  const ModelDescription m6 = load_model("ffsm6");
  EXPECT_EQ(m6.default_substeps, 10);
  EXPECT_EQ(PhysicsOptions::preset("default", m6).substeps, 10);
  EXPECT_EQ(load_model("ffsm6-heavy-coupling").default_substeps, 10);
  const ModelDescription roll = load_model("ffsm6-roll-wrist");
  EXPECT_EQ(roll.default_substeps, 0);
  EXPECT_EQ(PhysicsOptions::preset("default", roll).substeps, PhysicsOptions{}.substeps);
  // The split: the presets' own for ffsm6, the model's (fast: twice) for the roll wrist.
  EXPECT_EQ(m6.substep_rotation, 0.0);
  EXPECT_EQ(PhysicsOptions::preset("default", m6).max_substep_rotation, 0.05);
  EXPECT_EQ(PhysicsOptions::preset("fast", m6).max_substep_rotation, 0.1);
  EXPECT_EQ(roll.substep_rotation, 0.25);
  EXPECT_EQ(PhysicsOptions::preset("default", roll).max_substep_rotation, 0.25);
  EXPECT_EQ(PhysicsOptions::preset("fast", roll).max_substep_rotation, 0.5);
  EXPECT_EQ(load_model("ffsm6-heavy-coupling-roll-wrist").substep_rotation, 0.25);
  for (const char* bad : {"substep_rotation: 0.001\n", "substep_rotation: 0.9\n"}) {
    EXPECT_THROW(parse_model(std::string("name: x\n") + bad +
                                 "base: {mass: 1, size: 1, inertia: [1, 1, 1]}\n"
                                 "links:\n  - {mass: 1, length: 1, inertia: [1, 1, 1], axis: [0, "
                                 "0, 1], torque_limit: 1}\n",
                             "t.yaml"),
                 common::ConfigError)
        << bad;
  }
  try {
    parse_model(
        "name: x\ndefault_substeps: -2\nbase: {mass: 1, size: 1, inertia: [1, 1, 1]}\n"
        "links:\n  - {mass: 1, length: 1, inertia: [1, 1, 1], axis: [0, 0, 1], "
        "torque_limit: 1}\n",
        "bad.yaml");
    ADD_FAILURE() << "expected an error";
  } catch (const common::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("default_substeps"));
  }
}

TEST(Model, UnknownNameListsTheBuiltins) {
  try {
    load_model("ffsm7");
    FAIL();
  } catch (const common::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("ffsm7"));
    EXPECT_THAT(e.what(), HasSubstr("ffsm6-heavy-coupling"));
  }
}

TEST(Model, MissingFileNamesThePath) {
  EXPECT_THROW(
      {
        try {
          load_model("/nonexistent/arm.yaml");
        } catch (const common::ConfigError& e) {
          EXPECT_THAT(e.what(), HasSubstr("/nonexistent/arm.yaml"));
          throw;
        }
      },
      common::ConfigError);
}

}  // namespace
}  // namespace freefloat::envs
