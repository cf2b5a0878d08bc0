// F/T readings files (bridge/ft_readings.hpp) and `freefloat bridge
// payload-id` on them: a simulated payload's readings written as a user's
// file must give the payload back, and every ill-posed file is refused
// with the line and the reason.
#include "freefloat/bridge/ft_readings.hpp"
#include "freefloat/bridge/gravity.hpp"

#include "freefloat/common/random.hpp"

#include "bridge_e2e_util.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

namespace freefloat::bridge {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

Payload module_payload() {
  Payload p;
  p.mass = 4.2;
  p.cog = Eigen::Vector3d(0.012, -0.021, 0.085);
  p.bias_force = Eigen::Vector3d(1.5, -0.7, 2.0);
  p.bias_moment = Eigen::Vector3d(0.05, 0.02, -0.03);
  return p;
}

// `poses` readings of the payload at W, P, R angles drawn in +-150 deg, as
// CSV text in the documented columns (column order shuffled, a time column).
std::string readings_csv(const Payload& p, int poses, std::uint64_t seed, double noise = 0.0) {
  common::Rng rng(seed);
  std::ostringstream os;
  os.precision(10);
  os << "# robot B, 2026-12-20\nt_s,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm,r_deg,p_deg,w_deg\n";
  for (int i = 0; i < poses; ++i) {
    const double w = rng.uniform(-150, 150), pp = rng.uniform(-80, 80), r = rng.uniform(-150, 150);
    const Wrench wr = gravity_wrench(p, sensor_from_lab(w, pp, r));
    os << 0.5 * i;
    for (int k = 0; k < 3; ++k) os << "," << wr.force[k] + rng.normal(0, noise);
    for (int k = 0; k < 3; ++k) os << "," << wr.moment[k] + rng.normal(0, 0.1 * noise);
    os << "," << r << "," << pp << "," << w << "\n";
  }
  return os.str();
}

TEST(FtReadings, AFileOfSimulatedReadingsGivesThePayloadBack) {
  const Payload truth = module_payload();
  const auto readings = parse_ft_readings_csv(readings_csv(truth, 10, 3), "poses.csv");
  ASSERT_EQ(readings.size(), 10u);
  const PayloadFit fit = identify_payload(readings);
  EXPECT_NEAR(fit.payload.mass, 4.2, 1e-6);
  EXPECT_LT((fit.payload.cog - truth.cog).norm(), 1e-6);
  EXPECT_LT((fit.payload.bias_force - truth.bias_force).norm(), 1e-6);
}

TEST(FtReadings, FanucWprIsFixedAxisXyz) {
  // W = 90 deg alone turns the sensor about the lab's X, so the lab's Z
  // (up) is the sensor's +Y: Rx(90)^T maps Z to Y.
  const Eigen::Matrix3d R = sensor_from_lab(90, 0, 0);
  EXPECT_LT((R * Eigen::Vector3d::UnitZ() - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
  // Order: Rz(r) Ry(p) Rx(w), so (w, p) = (90, 90) differs from rotating in the other order.
  const Eigen::Matrix3d lab_from_sensor = sensor_from_lab(90, 90, 0).transpose();
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  EXPECT_LT((lab_from_sensor - expected).norm(), 1e-12);
}

TEST(FtReadings, IllPosedFilesAreRefusedWithTheLineAndTheReason) {
  const std::string header = "w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n";
  const auto refuses = [](const std::string& text, const std::string& message) {
    EXPECT_THAT([&] { parse_ft_readings_csv(text, "f.csv"); },
                ThrowsMessage<std::invalid_argument>(HasSubstr(message)))
        << text;
  };
  refuses("w_rad,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n",
          "f.csv:1: column 'w_rad': this reader takes w in deg (name the column w_deg");
  refuses("w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nmm,ty_nm,tz_nm\n", "takes tx in nm");
  refuses("w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm\n", "the header has no column tz_nm");
  refuses("w_deg,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n", "'w_deg' appears twice");
  refuses("w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm,mass\n", "unknown column 'mass'");
  refuses(header + "0,0,0,1,2,3,0,0\n", "f.csv:2: 8 fields, the header names 9");
  refuses(header + "0,0,0,1,2,nan,0,0,0\n", "f.csv:2: fz_n is 'nan', not a finite number");
  refuses(header + "0,0,0,1,2,x,0,0,0\n", "fz_n is 'x', not a finite number");
  refuses(header + "0,0,0,1,2,41200,0,0,0\n", "fz_n is 41200, beyond +-10 000 N (mN?)");
  refuses(header + "0,0,0,1,2,3,0,0,2500\n", "beyond +-1 000 N·m (N·mm?)");
  refuses(header + "0,400,0,1,2,3,0,0,0\n", "p_deg is 400, beyond +-360 degrees");
  refuses(header, "a header but no readings");
  refuses("", "no header line");
  // Poses that do not excite every parameter: identify_payload's refusal.
  std::string same = header;
  for (int i = 0; i < 6; ++i) same += "0,0,0,0,0,-41.2,0.8,0.5,0\n";
  const auto readings = parse_ft_readings_csv(same, "same.csv");
  EXPECT_THAT([&] { identify_payload(readings); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("30")));
}

TEST(FtReadingsCli, PayloadIdPrintsThePayloadAndRefusesABadFile) {
  const testing::TempDir dir("payload-id");
  const std::string file = dir.path + "/poses.csv";
  std::ofstream(file) << readings_csv(module_payload(), 12, 5, 0.05);
  const testing::CommandResult json =
      testing::run_freefloat("bridge payload-id --readings " + file + " --json");
  ASSERT_EQ(json.status, 0) << json.output;
  const auto j = nlohmann::json::parse(json.output.substr(json.output.find('{')));
  EXPECT_NEAR(j.at("mass_kg").get<double>(), 4.2, 0.03);
  EXPECT_NEAR(j.at("cog_m")[2].get<double>(), 0.085, 0.003);
  EXPECT_EQ(j.at("readings").get<int>(), 12);
  EXPECT_LT(j.at("rms_force_residual_n").get<double>(), 0.1);
  const testing::CommandResult text =
      testing::run_freefloat("bridge payload-id --readings " + file);
  ASSERT_EQ(text.status, 0) << text.output;
  EXPECT_THAT(text.output, HasSubstr("payload:   4."));
  EXPECT_THAT(text.output, HasSubstr(" kg, centre of gravity ("));
  EXPECT_THAT(text.output, HasSubstr("over 12 readings"));
  std::ofstream(dir.path + "/bad.csv") << "w_rad,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n";
  const testing::CommandResult bad =
      testing::run_freefloat("bridge payload-id --readings " + dir.path + "/bad.csv");
  EXPECT_NE(bad.status, 0);
  EXPECT_THAT(bad.output, HasSubstr("bad.csv:1: column 'w_rad'"));
}

}  // namespace
}  // namespace freefloat::bridge
