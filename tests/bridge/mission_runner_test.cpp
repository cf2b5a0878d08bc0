// The mission runner plans for the limits the controllers report (Stream
// Motion limit request), not for the robot file's: a stricter controller
// makes the same mission slower, and neither controller raises an alarm.
#include "freefloat/bridge/mission_runner.hpp"

#include "bridge_e2e_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace freefloat::bridge {
namespace {

using namespace freefloat::bridge::testing;

struct LimitsRun {
  MissionResult result;
  std::vector<SimAlarm> alarms_a, alarms_b;
};

LimitsRun run_against(double limit_scale, const std::string& policy_path) {
  const TestbedConfig tb = load_testbed_config(testbed_path());
  RobotSimOptions sa = sim_options(), sb = sim_options();
  sa.initial = tb.home_A;
  sb.initial = tb.home_B;
  sa.limit_scale = sb.limit_scale = limit_scale;
  RobotSim a(sa), b(sb);
  MissionRunOptions o;
  o.robot_a = a.url();
  o.robot_b = b.url();
  o.mission.max_steps = 40;
  o.client.status_timeout = std::chrono::milliseconds(300);
  o.client.connect_timeout = std::chrono::milliseconds(1000);
  MissionRunner runner(tb, o);
  const policy::Policy pol(policy::load_snapshot(policy_path));
  LimitsRun r;
  r.result = runner.run(pol, parse_target_pose("1.0950,0.1510,0.6384,0,0,0"));
  eventually([&] { return a.state() == SimState::kIdle && b.state() == SimState::kIdle; });
  r.alarms_a = a.alarms();
  r.alarms_b = b.alarms();
  return r;
}

TEST(MissionRunner, PlansForTheLimitsTheControllersReport) {
  const TempDir dir("runner-limits");
  const std::string policy = write_test_policy(dir.path + "/p.pb");
  const LimitsRun full = run_against(1.0, policy);
  ASSERT_TRUE(full.result.ok) << full.result.fault;
  // A controller reporting 0.3 x the file's velocity, acceleration and
  // jerk limits: the bridge slows the same mission down (both robots alike)
  // and the stricter controllers see no violation.
  const LimitsRun strict = run_against(0.3, policy);
  ASSERT_TRUE(strict.result.ok) << strict.result.fault;
  EXPECT_TRUE(strict.alarms_a.empty()) << strict.alarms_a.front().message;
  EXPECT_TRUE(strict.alarms_b.empty()) << strict.alarms_b.front().message;
  EXPECT_GT(strict.result.time_scale_a, 1.0);
  EXPECT_GT(strict.result.time_scale_a, full.result.time_scale_a * 1.05);
  EXPECT_EQ(strict.result.time_scale_a, strict.result.time_scale_b);
  EXPECT_GT(strict.result.samples_a, full.result.samples_a);
  std::cout << "time scale at the file's limits " << full.result.time_scale_a << " ("
            << full.result.samples_a << " samples), at 0.3 x " << strict.result.time_scale_a << " ("
            << strict.result.samples_a << " samples)\n";
}

}  // namespace
}  // namespace freefloat::bridge
