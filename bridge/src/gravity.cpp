#include "freefloat/bridge/gravity.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::bridge {
namespace {

// Moment residuals are divided by this lever (m) so that N and N·m weigh
// alike for a payload of ~0.1 m size (a wrist F/T sensor's usual range).
constexpr double kMomentScale = 0.1;

struct ReadingResidual {
  Eigen::Vector3d g_sensor;  // gravity in the sensor frame: R·gravity
  Eigen::Vector3d force, moment;
  bool with_bias;

  // p: [mass, cog(3), bias_force(3), bias_moment(3)]
  template <typename T>
  bool operator()(const T* mass, const T* cog, const T* bias, T* r) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    const V3 W = g_sensor.cast<T>() * mass[0];
    const Eigen::Map<const V3> c(cog);
    V3 bf = V3::Zero(), bm = V3::Zero();
    if (with_bias) {
      bf = V3(bias[0], bias[1], bias[2]);
      bm = V3(bias[3], bias[4], bias[5]);
    }
    const V3 F = W + bf;
    const V3 M = c.cross(W) + bm;
    for (int i = 0; i < 3; ++i) {
      r[i] = F[i] - T(force[i]);
      r[3 + i] = (M[i] - T(moment[i])) / T(kMomentScale);
    }
    return true;
  }
};

}  // namespace

Wrench gravity_wrench(const Payload& p, const Eigen::Matrix3d& R) {
  const Eigen::Vector3d W = R * (p.mass * p.gravity);  // eq. 7.1
  Wrench w;
  w.force = W + p.bias_force;
  w.moment = p.cog.cross(W) + p.bias_moment;  // eq. 7.2
  return w;
}

ContactWrench contact_wrench(const GravityReading& reading, const Payload& payload) {
  const Wrench g = gravity_wrench(payload, reading.R_sensor_from_inertial);
  ContactWrench c;
  c.force = reading.wrench.force - g.force;     // eq. 7.5
  c.moment = reading.wrench.moment - g.moment;  // eq. 7.6: r × F_c
  return c;
}

PayloadFit identify_payload(const std::vector<GravityReading>& readings,
                            const IdentifyOptions& options) {
  const std::size_t needed = options.estimate_bias ? 3 : 2;
  if (readings.size() < needed) {
    throw std::invalid_argument("payload identification needs at least " + std::to_string(needed) +
                                " readings in different orientations, got " +
                                std::to_string(readings.size()));
  }
  if (!options.gravity.allFinite() || options.gravity.norm() < 1e-6) {
    throw std::invalid_argument("payload identification: gravity must be a finite non-zero vector");
  }
  for (std::size_t i = 0; i < readings.size(); ++i) {
    const GravityReading& r = readings[i];
    if (!r.R_sensor_from_inertial.allFinite() || !r.wrench.force.allFinite() ||
        !r.wrench.moment.allFinite()) {
      throw std::invalid_argument("payload identification: reading " + std::to_string(i) +
                                  " is not finite");
    }
    if ((r.R_sensor_from_inertial * r.R_sensor_from_inertial.transpose() -
         Eigen::Matrix3d::Identity())
            .norm() > 1e-6) {
      throw std::invalid_argument("payload identification: the orientation of reading " +
                                  std::to_string(i) + " is not a rotation matrix");
    }
  }
  // Excitation: the mass and the bias separate only if the gravity direction
  // seen by the sensor varies, and the CoG is fixed by r0 × g only for
  // directions spanning a plane. So the (centred, with a bias) scatter of the
  // unit gravity directions must have a second eigenvalue well above zero.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const GravityReading& r : readings)
    mean += (r.R_sensor_from_inertial * options.gravity).normalized();
  mean /= double(readings.size());
  if (!options.estimate_bias) mean.setZero();
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const GravityReading& r : readings) {
    const Eigen::Vector3d u = (r.R_sensor_from_inertial * options.gravity).normalized() - mean;
    S += u * u.transpose() / double(readings.size());
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(S, Eigen::EigenvaluesOnly);
  // Three poses tilted 30° about two axes give 0.03; 1e-3 is a ~5° spread.
  if (!(eig.eigenvalues()(1) > 1e-3)) {
    throw std::invalid_argument(
        "payload identification: the " + std::to_string(readings.size()) +
        " poses do not excite every parameter (the gravity directions seen by the sensor are "
        "nearly parallel, spread " +
        std::to_string(std::sqrt(std::max(0.0, eig.eigenvalues()(1)))) +
        "); record poses at least 30 degrees apart, tilted about two different axes");
  }

  double mass = 0.0;
  for (const GravityReading& r : readings) mass += r.wrench.force.norm();
  mass /= double(readings.size()) * options.gravity.norm();
  double cog[3] = {0.0, 0.0, 0.0};
  double bias[6] = {0, 0, 0, 0, 0, 0};
  ceres::Problem problem;
  for (const GravityReading& r : readings) {
    auto* cost = new ceres::AutoDiffCostFunction<ReadingResidual, 6, 1, 3, 6>(
        new ReadingResidual{r.R_sensor_from_inertial * options.gravity, r.wrench.force,
                            r.wrench.moment, options.estimate_bias});
    problem.AddResidualBlock(cost, nullptr, &mass, cog, bias);
  }
  if (!options.estimate_bias) problem.SetParameterBlockConstant(bias);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 200;
  so.function_tolerance = 1e-14;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-12;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    throw std::runtime_error("payload identification: Ceres failed: " + summary.BriefReport());
  }

  PayloadFit fit;
  fit.readings = int(readings.size());
  fit.payload.mass = mass;
  fit.payload.cog = Eigen::Vector3d(cog[0], cog[1], cog[2]);
  fit.payload.bias_force = Eigen::Vector3d(bias[0], bias[1], bias[2]);
  fit.payload.bias_moment = Eigen::Vector3d(bias[3], bias[4], bias[5]);
  fit.payload.gravity = options.gravity;
  double sf = 0.0, sm = 0.0;
  for (const GravityReading& r : readings) {
    const Wrench w = gravity_wrench(fit.payload, r.R_sensor_from_inertial);
    sf += (w.force - r.wrench.force).squaredNorm();
    sm += (w.moment - r.wrench.moment).squaredNorm();
  }
  fit.rms_force_residual = std::sqrt(sf / (3.0 * double(readings.size())));
  fit.rms_moment_residual = std::sqrt(sm / (3.0 * double(readings.size())));
  return fit;
}

}  // namespace freefloat::bridge
