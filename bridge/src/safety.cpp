#include "freefloat/bridge/safety.hpp"
#include "freefloat/common/units.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace freefloat::bridge {
namespace {

std::string num(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct Violation {
  double ratio = 0.0;  // worst |x| / limit
  std::size_t sample = 0;
  int joint = 0;
  const char* quantity = "velocity";
  double value = 0.0;
  double limit = 0.0;
};

struct Peaks {
  Violation v, a, j;
};

// Finite differences as the controller sees them: from rest at `live`, over
// the samples, then into the hold after the last sample (3 repeats bring
// the difference chain back to rest).
Peaks finite_difference_peaks(const std::vector<JointVector>& q, const JointVector& live, double dt,
                              const JointLimits& lim) {
  Peaks pk;
  JointVector q1 = live, v1 = JointVector::Zero(), a1 = JointVector::Zero();
  const std::size_t n = q.size();
  for (std::size_t k = 0; k < n + 3; ++k) {
    const JointVector& qk = k < n ? q[k] : q[n - 1];
    const JointVector v = (qk - q1) / dt;
    const JointVector a = (v - v1) / dt;
    const JointVector j = (a - a1) / dt;
    for (int i = 0; i < kRobotJoints; ++i) {
      const auto upd = [&](Violation& w, double x, double l, const char* what) {
        const double r = std::abs(x) / l;
        if (r > w.ratio || std::isnan(r)) {
          w = {std::isnan(r) ? INFINITY : r, std::min(k, n - 1), i, what, x, l};
        }
      };
      upd(pk.v, v[i], lim.max_velocity[i], "velocity");
      upd(pk.a, a[i], lim.max_acceleration[i], "acceleration");
      upd(pk.j, j[i], lim.max_jerk[i], "jerk");
    }
    q1 = qk;
    v1 = v;
    a1 = a;
  }
  return pk;
}

std::string describe(const Violation& w, const char* unit) {
  return std::string("sample ").append(std::to_string(w.sample)) + ", J" +
         std::to_string(w.joint + 1) + " " + w.quantity + " " +
         num(std::abs(w.value) * common::kDegPerRad) + " " + unit + " exceeds the limit " +
         num(w.limit * common::kDegPerRad) + " " + unit + " (margin included)";
}

void check_positions(const std::vector<JointVector>& q, const JointLimits& lim, const char* what) {
  for (std::size_t k = 0; k < q.size(); ++k) {
    for (int i = 0; i < kRobotJoints; ++i) {
      const double x = q[k][i];
      if (!std::isfinite(x)) {
        throw SafetyError(std::string("safety: refused ") + what + ": sample " + std::to_string(k) +
                          ", J" + std::to_string(i + 1) + " is not finite");
      }
      if (x < lim.lower[i] || x > lim.upper[i]) {
        throw SafetyError(std::string("safety: refused ") + what + ": sample " + std::to_string(k) +
                          ", J" + std::to_string(i + 1) + " at " + num(x * common::kDegPerRad) +
                          " deg is outside its range [" + num(lim.lower[i] * common::kDegPerRad) +
                          ", " + num(lim.upper[i] * common::kDegPerRad) +
                          "] deg (margin included)");
      }
    }
  }
}

}  // namespace

SafetyLimits safety_limits(const JointLimits& robot, double margin, double margin_position_rad) {
  if (!(margin >= 0.05 && margin < 1.0)) {
    throw std::invalid_argument("safety: the rate margin must be in [0.05, 1), got " + num(margin));
  }
  if (!(margin_position_rad >= 0.0) || !std::isfinite(margin_position_rad)) {
    throw std::invalid_argument("safety: the position margin must be >= 0 rad, got " +
                                num(margin_position_rad));
  }
  SafetyLimits s;
  s.margin = margin;
  s.margin_position_rad = margin_position_rad;
  for (int i = 0; i < kRobotJoints; ++i) {
    const std::string J = std::string("J").append(std::to_string(i + 1));
    if (!std::isfinite(robot.lower[i]) || !std::isfinite(robot.upper[i]) ||
        !(robot.upper[i] - robot.lower[i] > 2.0 * margin_position_rad)) {
      throw std::invalid_argument(
          "safety: " + J + " position range [" + num(robot.lower[i]) + ", " + num(robot.upper[i]) +
          "] rad is empty or not finite with a " + num(margin_position_rad) + " rad margin");
    }
    for (double l : {robot.max_velocity[i], robot.max_acceleration[i], robot.max_jerk[i]}) {
      if (!(l > 0.0) || !std::isfinite(l)) {
        throw std::invalid_argument("safety: " + J + " has a velocity/acceleration/jerk limit of " +
                                    num(l) + "; every limit must be positive and finite");
      }
    }
  }
  s.limits.lower = robot.lower.array() + margin_position_rad;
  s.limits.upper = robot.upper.array() - margin_position_rad;
  s.limits.max_velocity = robot.max_velocity * (1.0 - margin);
  s.limits.max_acceleration = robot.max_acceleration * (1.0 - margin);
  s.limits.max_jerk = robot.max_jerk * (1.0 - margin);
  return s;
}

SafeTrajectory measure(const JointTrajectory& trajectory, const JointVector& live,
                       const SafetyLimits& limits) {
  SafeTrajectory s;
  s.trajectory = trajectory;
  if (trajectory.position.empty()) return s;
  const Peaks p =
      finite_difference_peaks(trajectory.position, live, trajectory.cycle_s, limits.limits);
  s.peak_velocity_ratio = p.v.ratio;
  s.peak_acceleration_ratio = p.a.ratio;
  s.peak_jerk_ratio = p.j.ratio;
  return s;
}

SafeTrajectory enforce_limits(const JointTrajectory& trajectory, const JointVector& live,
                              const SafetyLimits& limits, const SafetyOptions& options) {
  if (trajectory.position.empty()) throw SafetyError("safety: refused an empty trajectory");
  if (!(trajectory.cycle_s > 0.0) || !std::isfinite(trajectory.cycle_s)) {
    throw SafetyError("safety: refused a trajectory with cycle time " + num(trajectory.cycle_s) +
                      " s");
  }
  if (!(options.max_time_scale >= 1.0)) {
    throw std::invalid_argument("safety: max_time_scale must be >= 1, got " +
                                num(options.max_time_scale));
  }
  check_positions({live}, limits.limits, "the live position");
  check_positions(trajectory.position, limits.limits, "trajectory");
  for (int i = 0; i < kRobotJoints; ++i) {
    const double d = std::abs(trajectory.position.front()[i] - live[i]);
    if (d > options.start_tolerance_rad) {
      throw SafetyError("safety: refused trajectory: it starts " + num(d * common::kDegPerRad) +
                        " deg away from the live position on J" + std::to_string(i + 1) +
                        "; shape it from the live position read from the controller");
    }
  }
  const double dt = trajectory.cycle_s;
  Peaks p = finite_difference_peaks(trajectory.position, live, dt, limits.limits);
  const auto needed = [](const Peaks& pk) {
    return std::max({pk.v.ratio, std::sqrt(pk.a.ratio), std::cbrt(pk.j.ratio)});
  };
  const auto worst = [](const Peaks& pk) -> std::string {
    if (pk.v.ratio >= pk.a.ratio && pk.v.ratio >= pk.j.ratio) return describe(pk.v, "deg/s");
    if (pk.a.ratio >= pk.j.ratio) return describe(pk.a, "deg/s^2");
    return describe(pk.j, "deg/s^3");
  };
  SafeTrajectory out;
  out.time_scale = 1.0;
  if (needed(p) <= 1.0) {
    out.trajectory = trajectory;
  } else {
    if (!options.allow_time_scaling) {
      throw SafetyError("safety: refused trajectory (time scaling disabled): " + worst(p));
    }
    if (!std::isfinite(needed(p))) throw SafetyError("safety: refused trajectory: " + worst(p));
    double factor = 1.0;
    bool ok = false;
    for (int iter = 0; iter < 30; ++iter) {
      // Rates fall as 1/s, 1/s², 1/s³ under a time stretch s; 1 % extra per
      // round because resampling moves the peaks slightly.
      factor *= std::max(1.01, 1.01 * needed(p));
      if (factor > options.max_time_scale) break;
      out.trajectory = time_scale(trajectory, factor);
      p = finite_difference_peaks(out.trajectory.position, live, dt, limits.limits);
      if (needed(p) <= 1.0) {
        ok = true;
        break;
      }
    }
    if (!ok) {
      throw SafetyError("safety: refused trajectory: slowing it by up to " +
                        num(options.max_time_scale) +
                        "x (max_time_scale) does not bring it within limits: " + worst(p));
    }
    out.time_scale = factor;
    // Resampling can overshoot between samples: check positions again.
    check_positions(out.trajectory.position, limits.limits, "time-scaled trajectory");
  }
  out.peak_velocity_ratio = p.v.ratio;
  out.peak_acceleration_ratio = p.a.ratio;
  out.peak_jerk_ratio = p.j.ratio;
  return out;
}

CommandGuard::CommandGuard(SafetyLimits limits, double cycle_s, const JointVector& live)
    : limits_(std::move(limits)),
      dt_(cycle_s),
      q1_(live),
      v1_(JointVector::Zero()),
      a1_(JointVector::Zero()) {
  if (!(cycle_s > 0.0) || !std::isfinite(cycle_s)) {
    throw std::invalid_argument("safety: CommandGuard cycle time must be > 0 s, got " +
                                num(cycle_s));
  }
  check_positions({live}, limits_.limits, "the live position");
}

bool CommandGuard::would_pass(const JointVector& next, std::string* why) const {
  const JointLimits& l = limits_.limits;
  const JointVector v = (next - q1_) / dt_;
  const JointVector a = (v - v1_) / dt_;
  const JointVector j = (a - a1_) / dt_;
  for (int i = 0; i < kRobotJoints; ++i) {
    const std::string J = std::string("J").append(std::to_string(i + 1));
    std::string reason;
    if (!std::isfinite(next[i])) {
      reason = J + " is not finite";
    } else if (next[i] < l.lower[i] || next[i] > l.upper[i]) {
      reason = J + " at " + num(next[i] * common::kDegPerRad) + " deg is outside [" +
               num(l.lower[i] * common::kDegPerRad) + ", " + num(l.upper[i] * common::kDegPerRad) +
               "] deg";
    } else if (!(std::abs(v[i]) <= l.max_velocity[i])) {
      reason = J + " velocity " + num(std::abs(v[i]) * common::kDegPerRad) + " deg/s exceeds " +
               num(l.max_velocity[i] * common::kDegPerRad);
    } else if (!(std::abs(a[i]) <= l.max_acceleration[i])) {
      reason = J + " acceleration " + num(std::abs(a[i]) * common::kDegPerRad) +
               " deg/s^2 exceeds " + num(l.max_acceleration[i] * common::kDegPerRad);
    } else if (!(std::abs(j[i]) <= l.max_jerk[i])) {
      reason = J + " jerk " + num(std::abs(j[i]) * common::kDegPerRad) + " deg/s^3 exceeds " +
               num(l.max_jerk[i] * common::kDegPerRad);
    }
    if (!reason.empty()) {
      if (why) *why = reason + " (margin included)";
      return false;
    }
  }
  return true;
}

void CommandGuard::check(const JointVector& next) {
  std::string why;
  if (!would_pass(next, &why)) throw SafetyError("safety: command refused: " + why);
  const JointVector v = (next - q1_) / dt_;
  const JointVector a = (v - v1_) / dt_;
  q1_ = next;
  a1_ = a;
  v1_ = v;
}

}  // namespace freefloat::bridge
