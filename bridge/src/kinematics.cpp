#include "freefloat/bridge/kinematics.hpp"

#include <ceres/ceres.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

namespace freefloat::bridge {
namespace {

constexpr double kPi = std::numbers::pi;

// Orientation residuals are R - R_target scaled to metres by this length, so
// that one radian of orientation error weighs like ~0.5 m of position error:
// both matter at the flange of a ~1.8 m arm.
constexpr double kOrientationScale = 0.5;

template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;
template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;

// Precomputed fixed part of each joint: parent -> joint frame.
struct FixedJoint {
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  Eigen::Vector3d axis;
};

std::array<FixedJoint, kRobotJoints> fixed_joints(const RobotModel& m) {
  std::array<FixedJoint, kRobotJoints> out{};
  for (std::size_t i = 0; i < out.size(); ++i) {
    const JointGeometry& g = m.joints[i];
    out[i].R = (Eigen::AngleAxisd(g.origin_rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(g.origin_rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(g.origin_rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
    out[i].p = g.origin_xyz;
    out[i].axis = g.axis;
  }
  return out;
}

// Rodrigues rotation about a unit axis, written for any scalar (Ceres Jets).
template <typename T>
Mat3<T> axis_rotation(const Eigen::Vector3d& axis, const T& angle) {
  using std::cos;
  using std::sin;
  Mat3<T> K;
  K << T(0), T(-axis.z()), T(axis.y()), T(axis.z()), T(0), T(-axis.x()), T(-axis.y()), T(axis.x()),
      T(0);
  return Mat3<T>::Identity() + sin(angle) * K + (T(1) - cos(angle)) * (K * K);
}

// Flange rotation and position for joint values q (any scalar type).
template <typename T>
void chain(const std::array<FixedJoint, kRobotJoints>& joints, const Eigen::Isometry3d& flange,
           const T* q, Mat3<T>& R, Vec3<T>& p) {
  R.setIdentity();
  p.setZero();
  for (std::size_t i = 0; i < joints.size(); ++i) {
    p += R * joints[i].p.cast<T>();
    R = R * joints[i].R.cast<T>();
    R = R * axis_rotation(joints[i].axis, q[i]);
  }
  p += R * flange.translation().cast<T>();
  R = R * flange.linear().cast<T>();
}

struct PoseResidual {
  const std::array<FixedJoint, kRobotJoints>* joints;
  Eigen::Isometry3d flange;
  Eigen::Matrix3d R_target;
  Eigen::Vector3d p_target;

  template <typename T>
  bool operator()(const T* q, T* residual) const {
    Mat3<T> R;
    Vec3<T> p;
    chain(*joints, flange, q, R, p);
    for (int k = 0; k < 3; ++k) residual[k] = p[k] - T(p_target[k]);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        residual[3 + 3 * r + c] = T(kOrientationScale) * (R(r, c) - T(R_target(r, c)));
      }
    }
    return true;
  }
};

std::string fmt_vec(const Eigen::Vector3d& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.4f, %.4f, %.4f)", v.x(), v.y(), v.z());
  return buf;
}

bool finite_pose(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

}  // namespace

double position_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double orientation_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Quaterniond q(a.linear().transpose() * b.linear());
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

Kinematics::Kinematics(RobotModel model) : model_(std::move(model)) {}

Eigen::Isometry3d Kinematics::forward(const JointVector& q) const {
  const auto joints = fixed_joints(model_);
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  chain(joints, model_.flange, q.data(), R, p);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = p;
  return T;
}

std::array<Eigen::Isometry3d, kRobotJoints + 1> Kinematics::frames(const JointVector& q) const {
  std::array<Eigen::Isometry3d, kRobotJoints + 1> out{};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < kRobotJoints; ++i) {
    const JointGeometry& g = model_.joints[static_cast<std::size_t>(i)];
    T = T * Eigen::Translation3d(g.origin_xyz) *
        (Eigen::AngleAxisd(g.origin_rpy.z(), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(g.origin_rpy.y(), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(g.origin_rpy.x(), Eigen::Vector3d::UnitX())) *
        Eigen::AngleAxisd(q[i], g.axis);
    out[static_cast<std::size_t>(i)] = T;
  }
  out[kRobotJoints] = T * model_.flange;
  return out;
}

std::vector<JointVector> Kinematics::inverse_analytic(const Eigen::Isometry3d& target) const {
  std::vector<JointVector> out;
  if (!model_.has_opw || !finite_pose(target)) return out;
  const double a1 = model_.opw[0], a2 = model_.opw[1], b = model_.opw[2], c1 = model_.opw[3],
               c2 = model_.opw[4], c3 = model_.opw[5], c4 = model_.opw[6];
  // OPW (Brandstötter, Angerer, Hofbaur 2014) works on the tool0 pose.
  const Eigen::Isometry3d tool0 = target * model_.flange.inverse();
  const Eigen::Matrix3d& M = tool0.linear();
  const Eigen::Vector3d c = tool0.translation() - c4 * M.col(2);

  const double nx1 = std::sqrt(c.x() * c.x() + c.y() * c.y() - b * b) - a1;
  const double t1 = std::atan2(c.y(), c.x());
  const double t2 = std::atan2(b, nx1 + a1);
  const double th1[2] = {t1 - t2, t1 + t2 - kPi};

  const double dz = c.z() - c1;
  const double s1_2 = nx1 * nx1 + dz * dz;
  const double n2 = nx1 + 2.0 * a1;
  const double s2_2 = n2 * n2 + dz * dz;
  const double k_2 = a2 * a2 + c3 * c3;
  const double s1 = std::sqrt(s1_2), s2 = std::sqrt(s2_2);
  const double acs1 = std::acos((s1_2 + c2 * c2 - k_2) / (2.0 * s1 * c2));
  const double acs2 = std::acos((s2_2 + c2 * c2 - k_2) / (2.0 * s2 * c2));
  const double at1 = std::atan2(nx1, dz);
  const double at2 = std::atan2(n2, dz);
  const double th2[4] = {-acs1 + at1, acs1 + at1, -acs2 - at2, acs2 - at2};
  const double k = std::sqrt(k_2);
  const double off3 = std::atan2(a2, c3);
  const double ac3a = std::acos((s1_2 - c2 * c2 - k_2) / (2.0 * c2 * k));
  const double ac3b = std::acos((s2_2 - c2 * c2 - k_2) / (2.0 * c2 * k));
  const double th3[4] = {ac3a - off3, -ac3a - off3, ac3b - off3, -ac3b - off3};

  for (int i = 0; i < 4; ++i) {
    const double q1 = th1[i / 2];
    const double sn1 = std::sin(q1), cs1 = std::cos(q1);
    const double s23 = std::sin(th2[i] + th3[i]), c23 = std::cos(th2[i] + th3[i]);
    const double m = M(0, 2) * s23 * cs1 + M(1, 2) * s23 * sn1 + M(2, 2) * c23;
    const double q5 = std::atan2(std::sqrt(std::max(0.0, 1.0 - m * m)), m);
    double q4 = 0.0, q6 = 0.0;
    if (std::abs(q5) < 1e-9) {
      // Wrist singularity: only q4 + q6 is determined; put it all on q6.
      const Eigen::Matrix3d R03 = (Eigen::AngleAxisd(q1, Eigen::Vector3d::UnitZ()) *
                                   Eigen::AngleAxisd(th2[i] + th3[i], Eigen::Vector3d::UnitY()))
                                      .toRotationMatrix();
      const Eigen::Matrix3d R36 = R03.transpose() * M;
      q6 = std::atan2(R36(1, 0), R36(0, 0));
    } else {
      q4 = std::atan2(M(1, 2) * cs1 - M(0, 2) * sn1,
                      M(0, 2) * c23 * cs1 + M(1, 2) * c23 * sn1 - M(2, 2) * s23);
      q6 = std::atan2(M(0, 1) * s23 * cs1 + M(1, 1) * s23 * sn1 + M(2, 1) * c23,
                      -M(0, 0) * s23 * cs1 - M(1, 0) * s23 * sn1 - M(2, 0) * c23);
    }
    const double wrists[2][3] = {{q4, q5, q6}, {q4 + kPi, -q5, q6 - kPi}};
    for (const auto& w : wrists) {
      JointVector opw;
      opw << q1, th2[i], th3[i], w[0], w[1], w[2];
      if (!opw.allFinite()) continue;
      JointVector q;
      for (int j = 0; j < kRobotJoints; ++j) {
        q[j] = (opw[j] + model_.opw_offsets[j]) * model_.opw_signs[j];
        q[j] = std::remainder(q[j], 2.0 * kPi);  // into (-pi, pi]
      }
      out.push_back(q);
    }
  }
  // Branches shifted by a full turn where the joint's range allows (J4 and J6
  // of the M-20iD/25 span more than 360°).
  const std::size_t base_count = out.size();
  for (std::size_t s = 0; s < base_count; ++s) {
    for (int j = 0; j < kRobotJoints; ++j) {
      for (double shift : {-2.0 * kPi, 2.0 * kPi}) {
        JointVector q = out[s];
        q[j] += shift;
        if (q[j] >= model_.limits.lower[j] && q[j] <= model_.limits.upper[j]) out.push_back(q);
      }
    }
  }
  return out;
}

IkResult Kinematics::inverse(const Eigen::Isometry3d& target, const JointVector& reference,
                             const IkOptions& options) const {
  IkResult result;
  if (!finite_pose(target) || !reference.allFinite()) {
    result.best_position_residual = std::numeric_limits<double>::infinity();
    result.best_orientation_residual = std::numeric_limits<double>::infinity();
    result.error = "IK: the target pose or the reference joints are not finite";
    return result;
  }
  const auto joints = fixed_joints(model_);
  const JointLimits& lim = model_.limits;

  std::vector<JointVector> starts;
  starts.push_back(reference.cwiseMax(lim.lower).cwiseMin(lim.upper));
  {
    // Deterministic perturbations (a fixed low-discrepancy pattern), not random:
    // the same call always explores the same starts.
    for (int s = 0; s < options.perturbed_seeds; ++s) {
      JointVector d;
      for (int j = 0; j < kRobotJoints; ++j) {
        const double u = std::fmod(
            0.5 + (s + 1) * 0.6180339887498949 * (j + 1.0) + 0.7548776662466927 * (s + 1) * (j % 3),
            1.0);
        d[j] = (2.0 * u - 1.0) * options.seed_spread;
      }
      starts.push_back((starts.front() + d).cwiseMax(lim.lower).cwiseMin(lim.upper));
    }
  }
  if (options.analytic_seeds) {
    for (JointVector q : inverse_analytic(target)) {
      starts.push_back(q.cwiseMax(lim.lower).cwiseMin(lim.upper));
    }
  }

  result.best_position_residual = std::numeric_limits<double>::infinity();
  result.best_orientation_residual = std::numeric_limits<double>::infinity();
  double best_cost = std::numeric_limits<double>::infinity();
  bool outside_limits_only = false;

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = 1e-16;
  solver_options.gradient_tolerance = 1e-16;
  solver_options.parameter_tolerance = 1e-14;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;

  const auto add_solution = [&](const JointVector& q, double pe, double oe) {
    for (const IkSolution& s : result.solutions) {
      if ((s.q - q).cwiseAbs().maxCoeff() < options.duplicate_tolerance) return;
    }
    IkSolution sol;
    sol.q = q;
    sol.position_error = pe;
    sol.orientation_error = oe;
    sol.distance = (q - reference).cwiseAbs().maxCoeff();
    result.solutions.push_back(sol);
  };

  for (const JointVector& start : starts) {
    double q[kRobotJoints];
    for (int j = 0; j < kRobotJoints; ++j) q[j] = start[j];
    ceres::Problem problem;
    auto* cost = new ceres::AutoDiffCostFunction<PoseResidual, 12, kRobotJoints>(
        new PoseResidual{&joints, model_.flange, target.linear(), target.translation()});
    problem.AddResidualBlock(cost, nullptr, q);
    for (int j = 0; j < kRobotJoints; ++j) {
      problem.SetParameterLowerBound(q, j, lim.lower[j]);
      problem.SetParameterUpperBound(q, j, lim.upper[j]);
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    JointVector sol = Eigen::Map<JointVector>(q);
    const Eigen::Isometry3d reached = forward(sol);
    const double pe = position_error(reached, target);
    const double oe = orientation_error(reached, target);
    if (summary.final_cost < best_cost) {
      best_cost = summary.final_cost;
      result.best_position_residual = pe;
      result.best_orientation_residual = oe;
    }
    if (pe <= options.position_tolerance && oe <= options.orientation_tolerance) {
      if (within_position_limits(lim, sol)) {
        add_solution(sol, pe, oe);
        // The same pose with a joint turned by a full turn is another solution.
        for (int j = 0; j < kRobotJoints; ++j) {
          for (double shift : {-2.0 * kPi, 2.0 * kPi}) {
            JointVector alt = sol;
            alt[j] += shift;
            if (within_position_limits(lim, alt)) add_solution(alt, pe, oe);
          }
        }
      }
    }
  }
  // An analytic branch that reaches the pose only outside the limits tells
  // the user why the pose was refused.
  if (result.solutions.empty() && options.analytic_seeds) {
    for (const JointVector& q : inverse_analytic(target)) {
      const Eigen::Isometry3d reached = forward(q);
      if (position_error(reached, target) < 1e-6 && orientation_error(reached, target) < 1e-6 &&
          !within_position_limits(lim, q)) {
        outside_limits_only = true;
        break;
      }
    }
  }
  std::sort(result.solutions.begin(), result.solutions.end(),
            [](const IkSolution& a, const IkSolution& b) { return a.distance < b.distance; });
  if (result.solutions.empty()) {
    std::ostringstream msg;
    msg.precision(4);
    msg << "IK: flange pose at " << fmt_vec(target.translation()) << " m is unreachable for "
        << model_.name << ": the best of " << starts.size()
        << " starts leaves a position residual of " << result.best_position_residual
        << " m and an orientation residual of " << result.best_orientation_residual
        << " rad (tolerances " << options.position_tolerance << " m, "
        << options.orientation_tolerance << " rad)";
    if (outside_limits_only) msg << "; the pose has solutions, but only outside the joint limits";
    result.error = msg.str();
  }
  return result;
}

PathStep Kinematics::continue_path(const Eigen::Isometry3d& target, const JointVector& previous,
                                   const IkOptions& options) const {
  PathStep out;
  const JointLimits& lim = model_.limits;
  if (!finite_pose(target) || !previous.allFinite()) {
    out.error = "IK: the target pose or the previous joints are not finite";
    return out;
  }
  const auto move_time = [&](const JointVector& q, int* joint) {
    double worst = -1.0;
    int at = 0;
    for (int j = 0; j < kRobotJoints; ++j) {
      const double t = std::abs(q[j] - previous[j]) / lim.max_velocity[j];
      if (t > worst) {
        worst = t;
        at = j;
      }
    }
    if (joint != nullptr) *joint = at;
    return worst;
  };
  // Branches: exact OPW solutions (checked by FK), or the Ceres search.
  std::vector<JointVector> branches;
  bool limit_free = false;
  for (const JointVector& q : inverse_analytic(target)) {
    const Eigen::Isometry3d reached = forward(q);
    if (position_error(reached, target) <= options.position_tolerance &&
        orientation_error(reached, target) <= options.orientation_tolerance) {
      branches.push_back(q);
      limit_free = true;
    }
  }
  if (branches.empty()) {
    IkResult r = inverse(target, previous, options);
    if (!r) {
      out.error = r.error;
      return out;
    }
    for (const IkSolution& s : r.solutions) branches.push_back(s.q);
  }
  const double turn = 2.0 * kPi;
  double best = std::numeric_limits<double>::infinity();
  double best_unlimited = std::numeric_limits<double>::infinity();
  for (const JointVector& b : branches) {
    // Limit-free continuation: each joint at the whole turn nearest `previous`.
    JointVector u;
    for (int j = 0; j < kRobotJoints; ++j) {
      u[j] = b[j] + turn * std::round((previous[j] - b[j]) / turn);
    }
    if (limit_free) {
      const double tu = move_time(u, nullptr);
      if (tu < best_unlimited) {
        best_unlimited = tu;
        out.unlimited = u;
      }
    }
    // Inside the limits: every whole-turn value of each joint within its range
    // (at most two for a joint spanning less than two turns), all combinations.
    std::array<std::array<double, 3>, kRobotJoints> values{};
    std::array<int, kRobotJoints> count{};
    bool feasible = true;
    for (int j = 0; j < kRobotJoints && feasible; ++j) {
      for (int k = -2; k <= 2; ++k) {
        const double v = u[j] + turn * k;
        if (v >= lim.lower[j] && v <= lim.upper[j] && count[j] < 3) {
          values[j][static_cast<std::size_t>(count[j]++)] = v;
        }
      }
      feasible = count[j] > 0;
    }
    if (!feasible) continue;
    std::array<int, kRobotJoints> pick{};
    while (true) {
      JointVector q;
      for (int j = 0; j < kRobotJoints; ++j) q[j] = values[j][static_cast<std::size_t>(pick[j])];
      int joint = -1;
      const double t = move_time(q, &joint);
      if (t < best) {
        best = t;
        out.ok = true;
        out.q = q;
        out.move_time_s = t;
        out.limiting_joint = joint;
      }
      int j = 0;
      while (j < kRobotJoints && ++pick[j] >= count[j]) pick[j++] = 0;
      if (j == kRobotJoints) break;
    }
  }
  if (limit_free) {
    out.has_unlimited = true;
    out.unlimited_move_time_s = best_unlimited;
  }
  if (!out.ok) {
    std::ostringstream msg;
    msg.precision(4);
    msg << "IK: flange pose at " << fmt_vec(target.translation()) << " m has no solution of "
        << model_.name << " inside the joint limits";
    if (limit_free) {
      msg << " (it has " << branches.size() << " outside them)";
    }
    out.error = msg.str();
  }
  return out;
}

JointVector Kinematics::inverse_or_throw(const Eigen::Isometry3d& target,
                                         const JointVector& reference,
                                         const IkOptions& options) const {
  IkResult r = inverse(target, reference, options);
  if (!r) throw IkError(r.error);
  return r.best();
}

}  // namespace freefloat::bridge
