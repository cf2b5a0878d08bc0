#include "freefloat/bridge/disturbance.hpp"

#include "freefloat/bridge/ft_readings.hpp"
#include "freefloat/bridge/gravity.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace freefloat::bridge {
namespace {

using ::testing::HasSubstr;

Payload mockup() {
  Payload p;
  p.mass = 4.2;
  p.cog = Eigen::Vector3d(0.01, -0.02, 0.12);
  p.bias_force = Eigen::Vector3d(0.3, -0.1, 0.2);
  p.bias_moment = Eigen::Vector3d(0.01, 0.02, -0.01);
  return p;
}

// What the sensor reads at orientation R when the payload hangs on it and a
// push (lab-frame force through the CoG plus a body moment about it) acts.
GravityReading reading(const Payload& p, const Eigen::Matrix3d& R_sensor_from_lab,
                       const Eigen::Vector3d& push_force_lab = Eigen::Vector3d::Zero(),
                       const Eigen::Vector3d& push_moment_body = Eigen::Vector3d::Zero()) {
  GravityReading r;
  r.R_sensor_from_inertial = R_sensor_from_lab;
  r.wrench = gravity_wrench(p, R_sensor_from_lab);
  const Eigen::Vector3d f = R_sensor_from_lab * push_force_lab;  // sensor frame
  r.wrench.force += f;
  r.wrench.moment += p.cog.cross(f) + push_moment_body;
  return r;
}

std::vector<TimedReading> stream(const Payload& p, double seconds, double every,
                                 const Eigen::Vector3d& force_lab,
                                 const Eigen::Vector3d& moment_body = Eigen::Vector3d::Zero(),
                                 const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  std::vector<TimedReading> out;
  for (double t = 0.0; t <= seconds + 1e-9; t += every)
    out.push_back({.t = t, .reading = reading(p, R, force_lab, moment_body)});
  return out;
}

TargetBody body() {
  TargetBody b;
  b.mass = 12.0;
  b.inertia = Eigen::Vector3d(0.4, 0.5, 0.6).asDiagonal();
  b.position = Eigen::Vector3d(1.055, 0.0, 1.055);
  return b;
}

TEST(Disturbance, TheCompensatedPayloadAloneDoesNotMoveTheTarget) {
  const Payload p = mockup();
  std::vector<TimedReading> r;
  // The sensor turning through several orientations, no push: only weight and bias.
  for (int i = 0; i <= 100; ++i) {
    const double a = 0.02 * i;
    r.push_back({.t = 0.01 * i, .reading = reading(p, sensor_from_lab(30 * a, -20 * a, 45 * a))});
  }
  const std::vector<MotionSample> m = target_motion(r, p, body());
  ASSERT_GT(m.size(), 2u);
  EXPECT_LT((m.back().position - body().position).norm(), 1e-9);
  EXPECT_LT(m.back().velocity.norm(), 1e-9);
  EXPECT_LT(m.back().angular_velocity.norm(), 1e-9);
}

TEST(Disturbance, AHeldPushMovesTheCentreOfGravityAsNewtonSays) {
  const Payload p = mockup();
  const Eigen::Vector3d f(6.0, -1.2, 2.4);  // N, lab
  const std::vector<TimedReading> r = stream(p, 1.0, 0.004, f);
  const TargetBody b = body();
  const std::vector<MotionSample> m = target_motion(r, p, b);
  const double t = m.back().t;
  EXPECT_NEAR(t, 1.0, 1e-9);
  const Eigen::Vector3d a = f / b.mass;
  EXPECT_LT((m.back().velocity - a * t).norm(), 1e-9);
  EXPECT_LT((m.back().position - (b.position + 0.5 * a * t * t)).norm(), 1e-9);
  EXPECT_LT((m.back().force - f).norm(), 1e-9);
  // Samples every 4 ms (Stream Motion's period).
  EXPECT_NEAR(m[1].t - m[0].t, 0.004, 1e-12);
}

TEST(Disturbance, TheCompensationDelayShiftsTheMotion) {
  const Payload p = mockup();
  const Eigen::Vector3d f(3.0, 0.0, 0.0);
  const std::vector<TimedReading> r = stream(p, 1.0, 0.004, f);
  const std::vector<MotionSample> now = target_motion(r, p, body());
  const std::vector<MotionSample> late = target_motion(r, p, body(), {.compensation_delay_s = 0.2});
  EXPECT_NEAR(late.back().t, 1.2, 1e-9);
  for (const MotionSample& s : late) {
    if (s.t <= 0.2) {
      EXPECT_LT((s.position - body().position).norm(), 1e-12) << "moved before t_gc, t " << s.t;
    }
  }
  // The late motion at 1.2 s is the prompt one at 1.0 s.
  EXPECT_LT((late.back().position - now.back().position).norm(), 1e-9);
}

TEST(Disturbance, AMomentAboutTheCentreOfGravitySpinsTheTargetAboutThatAxis) {
  const Payload p = mockup();
  const Eigen::Vector3d moment(0.0, 0.0, 0.03);  // N·m about body z
  const std::vector<TimedReading> r = stream(p, 2.0, 0.004, Eigen::Vector3d::Zero(), moment);
  const TargetBody b = body();
  const std::vector<MotionSample> m = target_motion(r, p, b);
  const double alpha = 0.03 / 0.6;  // rad/s² about z
  const double t = m.back().t;
  EXPECT_NEAR(m.back().angular_velocity.z(), alpha * t, 1e-9);
  EXPECT_LT(m.back().angular_velocity.head<2>().norm(), 1e-12);
  const double yaw = Eigen::AngleAxisd(m.back().orientation).angle();
  EXPECT_NEAR(yaw, 0.5 * alpha * t * t, 1e-6);
  EXPECT_LT((m.back().position - b.position).norm(), 1e-12) << "a pure moment moves no CoG";
  // The W, P, R columns name the same rotation: a turn about z is R.
  EXPECT_NEAR(wpr_deg(m.back().orientation).z(), 0.5 * alpha * t * t * 180.0 / std::numbers::pi,
              1e-4);
}

TEST(Disturbance, ADeadbandIgnoresCompensationNoise) {
  const Payload p = mockup();
  const std::vector<TimedReading> r = stream(p, 1.0, 0.01, Eigen::Vector3d(0.05, 0.0, 0.0));
  const std::vector<MotionSample> m =
      target_motion(r, p, body(), {.force_deadband_n = 0.1, .moment_deadband_nm = 0.01});
  EXPECT_LT((m.back().position - body().position).norm(), 1e-12);
}

TEST(Disturbance, BadInputIsRefusedWithTheReason) {
  const Payload p = mockup();
  std::vector<TimedReading> r = stream(p, 0.1, 0.01, Eigen::Vector3d::Zero());
  const auto refused = [&](const std::vector<TimedReading>& readings, const TargetBody& b,
                           const DisturbanceOptions& o, const std::string& why) {
    try {
      target_motion(readings, p, b, o);
      ADD_FAILURE() << "accepted: " << why;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(why));
    }
  };
  refused({}, body(), {}, "no readings");
  std::vector<TimedReading> back = r;
  back[3].t = back[2].t;
  refused(back, body(), {}, "reading 3 at t");
  TargetBody massless = body();
  massless.mass = 0.0;
  refused(r, massless, {}, "mass must be > 0");
  TargetBody skew = body();
  skew.inertia(0, 1) = 0.3;
  refused(r, skew, {}, "symmetric positive definite");
  TargetBody negative = body();
  negative.inertia(2, 2) = -0.1;
  refused(r, negative, {}, "symmetric positive definite");
  refused(r, body(), {.compensation_delay_s = -1.0}, "compensation delay");
  refused(r, body(), {.step_s = 0.0}, "integration step");
  TargetBody nan = body();
  nan.velocity.x() = std::numeric_limits<double>::quiet_NaN();
  refused(r, nan, {}, "must be finite");
}

TEST(Disturbance, AStreamFileNeedsIncreasingTimes) {
  const std::string header = "t_s,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n";
  const auto timed = parse_timed_ft_readings_csv(
      header + "0.0,0,0,0,0,0,-41.2,0,0,0\n0.004,0,0,0,1,0,-41.2,0,0,0\n", "push.csv");
  ASSERT_EQ(timed.size(), 2u);
  EXPECT_DOUBLE_EQ(timed[1].t, 0.004);
  EXPECT_DOUBLE_EQ(timed[1].reading.wrench.force.x(), 1.0);
  EXPECT_THAT(
      [&] {
        parse_timed_ft_readings_csv(header + "0.1,0,0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0,0,0\n",
                                    "push.csv");
      },
      ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("push.csv:3: t_s 0.1")));
  EXPECT_THAT(
      [&] {
        parse_timed_ft_readings_csv(
            "w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n"
            "0,0,0,0,0,0,0,0,0\n",
            "poses.csv");
      },
      ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("no column t_s")));
}

TEST(Disturbance, MotionCsvHasItsHeaderAndOneLinePerSample) {
  const Payload p = mockup();
  const std::vector<MotionSample> m =
      target_motion(stream(p, 0.1, 0.01, Eigen::Vector3d(1, 0, 0)), p, body());
  const std::string csv = motion_csv(m);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line,
            "t_s,x_m,y_m,z_m,w_deg,p_deg,r_deg,vx_m_s,vy_m_s,vz_m_s,wx_rad_s,wy_rad_s,wz_rad_s,"
            "fx_n,fy_n,fz_n");
  std::size_t rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, m.size());
}

TEST(Disturbance, AMotionFileReadsBackAsTheMotionWritten) {
  const Payload p = mockup();
  // A push and a spin, so position, attitude and rates all change.
  const std::vector<MotionSample> m = target_motion(
      stream(p, 0.5, 0.01, Eigen::Vector3d(2, -1, 0.5), Eigen::Vector3d(0.05, 0.02, -0.03)), p,
      body());
  const std::vector<MotionSample> back = parse_motion_csv(motion_csv(m), "motion.csv");
  ASSERT_EQ(back.size(), m.size());
  for (std::size_t i = 0; i < m.size(); i += 10) {
    EXPECT_NEAR(back[i].t, m[i].t, 1e-9);
    EXPECT_LT((back[i].position - m[i].position).norm(), 1e-8);
    EXPECT_LT(back[i].orientation.angularDistance(m[i].orientation), 1e-7);
    EXPECT_LT((back[i].velocity - m[i].velocity).norm(), 1e-8);
    EXPECT_LT((back[i].angular_velocity - m[i].angular_velocity).norm(), 1e-8);
  }
  EXPECT_GT(m.back().orientation.angularDistance(m.front().orientation), 1e-3);
}

TEST(Disturbance, AMotionFileNeedsItsColumnsFiniteValuesAndIncreasingTimes) {
  const auto refused = [](const std::string& text) {
    try {
      parse_motion_csv(text, "m.csv");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string header = "t_s,x_m,y_m,z_m,w_deg,p_deg,r_deg\n";
  EXPECT_EQ(parse_motion_csv(header + "0,1,0,1,0,0,0\n0.1,1,0,1,0,0,90\n", "m.csv").size(), 2u);
  EXPECT_THAT(refused("t_s,x_m,y_m,z_m,w_deg,p_deg\n0,1,0,1,0,0\n"), HasSubstr("no column r_deg"));
  EXPECT_THAT(refused("t_s,x_m,y_m,z_m,w_deg,p_deg,r_deg,x_mm\n"),
              HasSubstr("unknown column 'x_mm'"));
  EXPECT_THAT(refused(header + "0,1,0,1,0,0,nan\n"), HasSubstr("m.csv:2: r_deg is 'nan'"));
  EXPECT_THAT(refused(header + "0,1,0,1,0,0,0\n0,1,0,1,0,0,0\n"), HasSubstr("does not follow"));
  EXPECT_THAT(refused(header + "0,1,0,1,0,0\n"), HasSubstr("6 fields, the header names 7"));
  EXPECT_THAT(refused(header), HasSubstr("a header but no samples"));
  EXPECT_THAT(refused(""), HasSubstr("no header line"));
  EXPECT_THAT([] { read_motion_csv("/nonexistent/motion.csv"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("cannot open")));
}

TEST(Disturbance, APoseBetweenSamplesIsInterpolatedAndHeldAtTheEnds) {
  std::vector<MotionSample> m(2);
  m[0].t = 1.0;
  m[1].t = 2.0;
  m[1].position = Eigen::Vector3d(1.0, 0.0, 0.0);
  m[1].orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
  const Eigen::Isometry3d mid = motion_pose_at(m, 1.25);
  EXPECT_NEAR(mid.translation().x(), 0.25, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(mid.linear()).angle(), 0.1, 1e-12);
  EXPECT_NEAR(motion_pose_at(m, 0.0).translation().x(), 0.0, 1e-15);
  EXPECT_NEAR(motion_pose_at(m, 9.0).translation().x(), 1.0, 1e-15);
  EXPECT_THROW(motion_pose_at({}, 0.0), std::invalid_argument);
}

// The sensor loop end to end without hardware: a scripted push moves the
// target; the sensor's readings along that motion (payload weight, bias,
// push), written and read back as a readings file, are compensated and
// integrated again; the reconstruction follows the scripted motion.
TEST(Disturbance, ReadingsOfAScriptedPushReconstructTheScriptedMotion) {
  const Payload p = mockup();
  TargetBody b = body();
  b.angular_velocity = Eigen::Vector3d(0.0, 0.02, 0.0);
  const std::vector<ScriptedPush> pushes = {
      {.start_s = 0.5, .end_s = 1.5, .force_lab = Eigen::Vector3d(3.0, -2.0, 1.0)},
      {.start_s = 1.0, .end_s = 2.0, .moment_body = Eigen::Vector3d(0.02, 0.0, -0.03)}};
  const std::vector<MotionSample> truth = scripted_motion(b, pushes, 3.0);
  const std::vector<TimedReading> readings = readings_of(truth, p, 250.0);
  ASSERT_EQ(readings.size(), 751u);  // every 4 ms from 0 to 3 s
  const std::vector<TimedReading> back =
      parse_timed_ft_readings_csv(readings_csv(readings), "push.csv");
  const std::vector<MotionSample> seen = target_motion(back, p, b);
  double worst_position = 0.0, worst_angle = 0.0;
  for (const MotionSample& s : seen) {
    const Eigen::Isometry3d want = motion_pose_at(truth, s.t);
    worst_position = std::max(worst_position, (want.translation() - s.position).norm());
    worst_angle =
        std::max(worst_angle, Eigen::Quaterniond(want.linear()).angularDistance(s.orientation));
  }
  // 1 s of 3.7 N on 12 kg moves it ~0.15 m, the moment turns it ~0.1 rad.
  // With the pushes changing on the readings' 4 ms clock the chain is exact
  // (to rounding); on a 3 ms clock (333 Hz) each push edge falls between
  // two readings, and the held push is off by up to one period there.
  EXPECT_GT((truth.back().position - truth.front().position).norm(), 0.1);
  EXPECT_GT(truth.back().orientation.angularDistance(truth.front().orientation), 0.05);
  EXPECT_LT(worst_position, 1e-9);
  EXPECT_LT(worst_angle, 1e-9);
  const std::vector<MotionSample> off_clock = target_motion(readings_of(truth, p, 333.0), p, b);
  double off_position = 0.0, off_angle = 0.0;
  for (const MotionSample& s : off_clock) {
    const Eigen::Isometry3d want = motion_pose_at(truth, s.t);
    off_position = std::max(off_position, (want.translation() - s.position).norm());
    off_angle =
        std::max(off_angle, Eigen::Quaterniond(want.linear()).angularDistance(s.orientation));
  }
  EXPECT_LT(off_position, 1e-3);
  EXPECT_LT(off_angle, 1e-3);
  std::cerr << "333 Hz: worst position " << off_position << " m, angle " << off_angle << " rad\n";
  EXPECT_THROW(scripted_motion(b, {{.start_s = 2.0, .end_s = 1.0}}, 3.0), std::invalid_argument);
  EXPECT_THROW(scripted_motion(b, pushes, 0.0), std::invalid_argument);
  EXPECT_THROW(readings_of(truth, p, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::bridge
