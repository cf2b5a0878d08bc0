#include "freefloat/bridge/gravity.hpp"
#include "freefloat/common/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace fb = freefloat::bridge;

namespace {

Eigen::Matrix3d random_rotation(freefloat::common::Rng& rng) {
  Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  return q.normalized().toRotationMatrix();
}

fb::Payload truth() {
  fb::Payload p;
  p.mass = 4.2;                                   // kg: a mock-up satellite module
  p.cog = Eigen::Vector3d(0.012, -0.021, 0.085);  // m, sensor frame
  p.bias_force = Eigen::Vector3d(1.5, -0.7, 2.0);
  p.bias_moment = Eigen::Vector3d(0.05, 0.02, -0.03);
  return p;
}

// Readings in n random poses with Gaussian noise (sigma 0.05 N, 0.005 N m:
// an ATI Mini45's resolution class, scaled up tenfold).
std::vector<fb::GravityReading> readings(const fb::Payload& p, int n, std::uint64_t seed,
                                         double sf = 0.05, double sm = 0.005) {
  freefloat::common::Rng rng(seed);
  std::vector<fb::GravityReading> out;
  for (int i = 0; i < n; ++i) {
    fb::GravityReading r;
    r.R_sensor_from_inertial = random_rotation(rng);
    r.wrench = fb::gravity_wrench(p, r.R_sensor_from_inertial);
    for (int k = 0; k < 3; ++k) {
      r.wrench.force[k] += rng.normal(0.0, sf);
      r.wrench.moment[k] += rng.normal(0.0, sm);
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace

TEST(Gravity, WrenchFollowsEquations71And72) {
  fb::Payload p;
  p.mass = 2.0;
  p.cog = Eigen::Vector3d(0, 0, 0.1);
  // Sensor aligned with the inertial frame: weight straight down the -z axis, no moment.
  fb::Wrench w = fb::gravity_wrench(p, Eigen::Matrix3d::Identity());
  EXPECT_LT((w.force - Eigen::Vector3d(0, 0, -2 * 9.80665)).norm(), 1e-12);
  EXPECT_LT(w.moment.norm(), 1e-12);
  // Sensor tilted 90° about x: gravity along the sensor's y; moment r0 × F about x.
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix().transpose();
  w = fb::gravity_wrench(p, R);
  EXPECT_LT((w.force - Eigen::Vector3d(0, -2 * 9.80665, 0)).norm(), 1e-9);
  EXPECT_LT((w.moment - Eigen::Vector3d(0.1 * 2 * 9.80665, 0, 0)).norm(), 1e-9);
}

TEST(Gravity, ContactWrenchRemovesGravityAndBias) {
  const fb::Payload p = truth();
  freefloat::common::Rng rng(4);
  const Eigen::Vector3d Fc(3.0, -1.0, 5.0), r(0.05, 0.02, 0.15);
  fb::GravityReading reading;
  reading.R_sensor_from_inertial = random_rotation(rng);
  const fb::Wrench g = fb::gravity_wrench(p, reading.R_sensor_from_inertial);
  reading.wrench.force = g.force + Fc;             // eq. 7.3
  reading.wrench.moment = g.moment + r.cross(Fc);  // eq. 7.4
  const fb::ContactWrench c = fb::contact_wrench(reading, p);
  EXPECT_LT((c.force - Fc).norm(), 1e-12);
  EXPECT_LT((c.moment - r.cross(Fc)).norm(), 1e-12);
}

TEST(Gravity, IdentifiesMassAndCogFromNoisyReadings) {
  // Stated error: 12 poses, noise 0.05 N / 0.005 N m -> mass within 0.02 kg
  // (0.5 %) and CoG within 2 mm, biases within 0.05 N / 0.005 N m.
  const fb::Payload p = truth();
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const fb::PayloadFit fit = fb::identify_payload(readings(p, 12, seed));
    EXPECT_NEAR(fit.payload.mass, p.mass, 0.02) << "seed " << seed;
    EXPECT_LT((fit.payload.cog - p.cog).norm(), 0.002) << "seed " << seed;
    EXPECT_LT((fit.payload.bias_force - p.bias_force).norm(), 0.05);
    EXPECT_LT((fit.payload.bias_moment - p.bias_moment).norm(), 0.005);
    EXPECT_LT(fit.rms_force_residual, 0.1);
    EXPECT_EQ(fit.readings, 12);
  }
  // Noise-free readings are recovered exactly.
  const fb::PayloadFit exact = fb::identify_payload(readings(p, 6, 9, 0.0, 0.0));
  EXPECT_NEAR(exact.payload.mass, p.mass, 1e-8);
  EXPECT_LT((exact.payload.cog - p.cog).norm(), 1e-8);
}

TEST(Gravity, TaredReadingsWithoutBias) {
  fb::Payload p = truth();
  p.bias_force.setZero();
  p.bias_moment.setZero();
  fb::IdentifyOptions o;
  o.estimate_bias = false;
  const fb::PayloadFit fit = fb::identify_payload(readings(p, 4, 3), o);
  EXPECT_NEAR(fit.payload.mass, p.mass, 0.03);
  EXPECT_LT((fit.payload.cog - p.cog).norm(), 0.003);
  EXPECT_EQ(fit.payload.bias_force, Eigen::Vector3d::Zero());
}

TEST(Gravity, RejectsTooFewPoorOrBadReadings) {
  const fb::Payload p = truth();
  EXPECT_THROW(fb::identify_payload(readings(p, 2, 1)), std::invalid_argument);
  // Every reading in the same orientation: the CoG and bias cannot be separated.
  std::vector<fb::GravityReading> same = readings(p, 8, 1);
  for (auto& r : same) r.R_sensor_from_inertial = same.front().R_sensor_from_inertial;
  try {
    fb::identify_payload(same);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("30 degrees"), std::string::npos) << e.what();
  }
  std::vector<fb::GravityReading> bad = readings(p, 5, 1);
  bad[3].wrench.moment.y() = std::nan("");
  try {
    fb::identify_payload(bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("reading 3"), std::string::npos) << e.what();
  }
  std::vector<fb::GravityReading> notrot = readings(p, 5, 1);
  notrot[1].R_sensor_from_inertial *= 2.0;
  EXPECT_THROW(fb::identify_payload(notrot), std::invalid_argument);
}
