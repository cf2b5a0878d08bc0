// Rollout CSV (spec §7): layout, round trip through the binary, and every
// kind of bad input refused with line and column.
#include "freefloat/envs/rollout.hpp"
#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace freefloat::envs {
namespace {

using ::testing::HasSubstr;

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) out.push_back(line);
  return out;
}

TEST(Rollout, HeaderIsTheSpecLayout) {
  EXPECT_EQ(rollout_csv_header(3),
            "t,base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz,q1,q2,q3,dq1,dq2,dq3,"
            "ee_x,ee_y,ee_z,ee_qw,ee_qx,ee_qy,ee_qz,px,py,pz,lx,ly,lz");
  EXPECT_EQ(split(rollout_csv_header(6)).size(), 8u + 12u + 13u);
}

TEST(Rollout, OneRowAtStartAndOnePerStepWithFullPrecision) {
  const ModelDescription m = load_model("ffsm6");
  const TorqueTable t = moderate_torques(m, 4, 10, 0.025);
  Physics sim(m);
  const std::vector<std::string> rows = lines_of(rollout_csv(sim, t));
  ASSERT_EQ(rows.size(), 1u + 1u + 10u);
  const auto first = split(rows[1]);
  ASSERT_EQ(first.size(), 33u);
  EXPECT_EQ(std::stod(first[0]), 0.0);
  EXPECT_DOUBLE_EQ(std::stod(first[3]), 0.0);     // base_z
  EXPECT_DOUBLE_EQ(std::stod(first[4]), 1.0);     // base_qw
  EXPECT_DOUBLE_EQ(std::stod(first[22]), 2.725);  // ee_z at home
  const auto last = split(rows.back());
  EXPECT_NEAR(std::stod(last[0]), 0.25, 1e-12);
  // %.17g: the text round-trips the double exactly.
  Physics again(m);
  for (const auto& u : t.u) again.step(u);
  EXPECT_EQ(std::stod(last[8]), again.state().q[0]);
  for (const auto& row : rows) {
    for (const auto& cell : split(row)) EXPECT_EQ(cell.find("nan"), std::string::npos);
  }
}

TEST(Rollout, QuaternionsKeepWNonNegative) {
  // Half a turn of J1 and beyond brings w through zero; the output keeps w >= 0.
  const ModelDescription m = load_model("ffsm6");
  Physics sim(m);
  JointVector q = JointVector::Zero(6);
  q[0] = 3.5;  // > pi: the naive quaternion has w < 0
  sim.reset({q, {}, {}});
  std::string row;
  append_rollout_row(sim.state(), 0.0, row);
  const auto cells = split(row);
  EXPECT_GE(std::stod(cells[4 + 0 + 12 + 7]), 0.0);  // ee_qw
  EXPECT_GE(std::stod(cells[4]), 0.0);               // base_qw
}

TEST(Rollout, TorqueCsvRoundTrips) {
  const ModelDescription m = load_model("ffsm3");
  const TorqueTable t = moderate_torques(m, 8, 20, 0.025);
  const TorqueTable back = parse_torque_csv(torque_csv(t), "mem", m, 0.025);
  ASSERT_EQ(back.u.size(), t.u.size());
  for (std::size_t k = 0; k < t.u.size(); ++k) {
    EXPECT_EQ(back.t[k], t.t[k]);
    EXPECT_EQ(back.u[k], t.u[k]);
  }
  // CRLF line ends and a trailing newline are fine.
  EXPECT_EQ(
      parse_torque_csv("t,u1,u2,u3\r\n0,1,2,3\r\n0.025,0,0,0\r\n\n", "crlf", m, 0.025).u.size(),
      2u);
}

struct BadCsv {
  const char* what;
  std::string text;
  std::vector<std::string> expected;
};

class BadTorqueCsv : public ::testing::TestWithParam<BadCsv> {};

TEST_P(BadTorqueCsv, IsRefusedWithLineAndColumn) {
  const ModelDescription m = load_model("ffsm3");  // limits 3 N·m
  const BadCsv& c = GetParam();
  try {
    parse_torque_csv(c.text, "in.csv", m, 0.025);
    FAIL() << "accepted: " << c.what;
  } catch (const CsvError& e) {
    for (const auto& s : c.expected) EXPECT_THAT(e.what(), HasSubstr(s)) << c.what;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Rollout, BadTorqueCsv,
    ::testing::Values(
        BadCsv{"empty", "", {"in.csv: line 1", "empty file", "t,u1,u2,u3"}},
        BadCsv{"whitespace only", "  \n\n", {"empty file"}},
        BadCsv{"header only", "t,u1,u2,u3\n", {"line 2", "no data rows"}},
        BadCsv{"wrong header", "t,u1,u2\n0,1,1\n", {"line 1", "wrong header", "t,u1,u2,u3"}},
        BadCsv{"wrong column count",
               "t,u1,u2,u3\n0,1,1,1\n0.025,1,1\n",
               {"line 3", "3 columns, expected 4"}},
        BadCsv{"non-numeric",
               "t,u1,u2,u3\n0,1,abc,1\n",
               {"line 2, column 3", "'abc' is not a number"}},
        BadCsv{"empty cell", "t,u1,u2,u3\n0,1,,1\n", {"line 2, column 3", "not a number"}},
        BadCsv{"trailing junk", "t,u1,u2,u3\n0,1,2x,1\n", {"line 2, column 3", "'2x'"}},
        BadCsv{"nan", "t,u1,u2,u3\n0,1,1,nan\n", {"line 2, column 4", "not finite"}},
        BadCsv{"inf", "t,u1,u2,u3\n0,inf,1,1\n", {"line 2, column 2", "not finite"}},
        BadCsv{"over the limit",
               "t,u1,u2,u3\n0,1,1,1\n0.025,1,-3.5,1\n",
               {"line 3, column 3", "u2 = -3.5", "±3", "refused, not clipped"}},
        BadCsv{"t not increasing",
               "t,u1,u2,u3\n0,1,1,1\n0,1,1,1\n",
               {"line 3, column 1", "does not increase"}},
        BadCsv{"t decreasing",
               "t,u1,u2,u3\n0.05,1,1,1\n0.025,1,1,1\n",
               {"line 3, column 1", "does not increase"}},
        BadCsv{"spacing differs from dt",
               "t,u1,u2,u3\n0,1,1,1\n0.1,1,1,1\n",
               {"line 3", "control step is 0.025", "--dt"}},
        BadCsv{
            "blank line inside", "t,u1,u2,u3\n0,1,1,1\n\n0.025,1,1,1\n", {"line 3", "blank line"}}),
    [](const ::testing::TestParamInfo<BadCsv>& info) {
      std::string n = info.param.what;
      for (char& ch : n) {
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      }
      return n;
    });

TEST(Rollout, MissingTorqueFileNamesThePath) {
  try {
    read_torque_csv("/nonexistent/in.csv", load_model("ffsm6"), 0.025);
    FAIL();
  } catch (const CsvError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/in.csv"));
  }
}

// --- through the binary -------------------------------------------------

struct CliResult {
  int status;
  std::string output;
};

CliResult run_binary(const std::string& args) {
  const std::string log = ::testing::TempDir() + "/rollout_cli_" +
                          ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".log";
  const std::string cmd = std::string(FREEFLOAT_BINARY) + " " + args + " > " + log + " 2>&1";
  const int raw = std::system(cmd.c_str());
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, text.str()};
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(RolloutCli, RoundTripMatchesTheLibrary) {
  const ModelDescription m = load_model("ffsm6");
  const TorqueTable t = moderate_torques(m, 12, 40, 0.025);
  const std::string in = write_temp("rt_in.csv", torque_csv(t));
  const std::string out = ::testing::TempDir() + "/rt_out.csv";
  const CliResult r = run_binary("rollout --model ffsm6 --torques " + in + " --out " + out);
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream file(out);
  std::stringstream text;
  text << file.rdbuf();
  Physics sim(m, PhysicsOptions::preset("default", m));  // the model's default substeps, as the CLI
  EXPECT_EQ(text.str(), rollout_csv(sim, t));
  const auto rows = lines_of(text.str());
  ASSERT_EQ(rows.size(), 42u);
  EXPECT_EQ(rows[0], rollout_csv_header(6));
}

TEST(RolloutCli, SubstepsAndDtOptionsAreUsed) {
  const ModelDescription m = load_model("ffsm3");
  PhysicsOptions o;
  o.control_dt = 0.01;
  o.substeps = 3;
  const TorqueTable t = moderate_torques(m, 2, 30, 0.01);
  const std::string in = write_temp("dt_in.csv", torque_csv(t));
  const std::string out = ::testing::TempDir() + "/dt_out.csv";
  const CliResult r =
      run_binary("rollout --model ffsm3 --dt 0.01 --substeps 3 --torques " + in + " --out " + out);
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream file(out);
  std::stringstream text;
  text << file.rdbuf();
  Physics sim(m, o);
  EXPECT_EQ(text.str(), rollout_csv(sim, t));
}

TEST(RolloutCli, OverLimitTorqueExitsOneWithTheMessage) {
  const std::string in =
      write_temp("bad_in.csv", "t,u1,u2,u3,u4,u5,u6\n0,0,0,0,0,0,0\n0.025,0,0,0,3.5,0,0\n");
  const std::string out = ::testing::TempDir() + "/bad_out.csv";
  std::remove(out.c_str());
  const CliResult r = run_binary("rollout --model ffsm6 --torques " + in + " --out " + out);
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("freefloat: error: "));
  EXPECT_THAT(r.output, HasSubstr("line 3, column 5"));
  EXPECT_THAT(r.output, HasSubstr("u4 = 3.5"));
  EXPECT_FALSE(std::ifstream(out).good()) << "no output on refusal";
}

TEST(RolloutCli, UnknownModelExitsOne) {
  const std::string in = write_temp("m_in.csv", "t,u1\n0,0\n");
  const CliResult r = run_binary("rollout --model nosuch --torques " + in + " --out /tmp/x.csv");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.output, HasSubstr("unknown model 'nosuch'"));
}

}  // namespace
}  // namespace freefloat::envs
