#include "freefloat/bridge/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace freefloat::bridge {
namespace {

// One quintic per joint on [0, h] in normalised time tau = t / h.
struct Quintic {
  JointVector c[6];
  double h = 1.0;

  static Quintic hermite(const JointVector& p0, const JointVector& v0, const JointVector& a0,
                         const JointVector& p1, const JointVector& v1, const JointVector& a1,
                         double h) {
    Quintic q;
    q.h = h;
    const JointVector dp = p1 - p0;
    const JointVector hv0 = h * v0, hv1 = h * v1;
    const JointVector h2a0 = h * h * a0, h2a1 = h * h * a1;
    q.c[0] = p0;
    q.c[1] = hv0;
    q.c[2] = 0.5 * h2a0;
    q.c[3] = 10.0 * dp - 6.0 * hv0 - 4.0 * hv1 - 1.5 * h2a0 + 0.5 * h2a1;
    q.c[4] = -15.0 * dp + 8.0 * hv0 + 7.0 * hv1 + 1.5 * h2a0 - h2a1;
    q.c[5] = 6.0 * dp - 3.0 * hv0 - 3.0 * hv1 - 0.5 * h2a0 + 0.5 * h2a1;
    return q;
  }

  void eval(double t, JointVector& p, JointVector& v, JointVector& a) const {
    const double s = std::clamp(t / h, 0.0, 1.0);
    p = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
    v = (c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])))) / h;
    a = (2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]))) / (h * h);
  }

  // True if |v|, |a|, |jerk| stay within fraction x limits (dense check; the
  // jerk is a quadratic in tau, its extremes at the ends or the vertex).
  bool within(const JointLimits& l, double fraction) const {
    constexpr int kChecks = 64;
    for (int k = 0; k <= kChecks; ++k) {
      JointVector p, v, a;
      eval(h * k / kChecks, p, v, a);
      const double s = double(k) / kChecks;
      const JointVector j = (6.0 * c[3] + s * (24.0 * c[4] + s * 60.0 * c[5])) / (h * h * h);
      for (int i = 0; i < kRobotJoints; ++i) {
        if (std::abs(v[i]) > fraction * l.max_velocity[i] ||
            std::abs(a[i]) > fraction * l.max_acceleration[i] ||
            std::abs(j[i]) > fraction * l.max_jerk[i]) {
          return false;
        }
      }
    }
    return true;
  }
};

// The shortest duration >= t_min (on a 5 % grid) for which make(T) stays
// within the limits. Throws if none up to 120 s does (cannot happen for the
// segments built here, whose rates shrink or stay bounded as T grows).
template <typename Make>
double fit_duration(double t_min, const JointLimits& l, double fraction, Make make,
                    const char* what) {
  double T = std::max(t_min, 1e-3);
  while (!make(T).within(l, fraction)) {
    T *= 1.05;
    if (T > 120.0) {
      throw std::invalid_argument(std::string("trajectory: no ") + what +
                                  " segment of up to 120 s stays within the approach limits");
    }
  }
  return T;
}

// Limits for the approach/stop segments: the planned fraction of the robot's,
// but never below what the path itself needs at the junction (a path that
// starts or ends fast is slowed by the safety layer, not here).
JointLimits junction_limits(const JointLimits& l, double fraction, const JointVector& v_path) {
  JointLimits out = l;
  for (int i = 0; i < kRobotJoints; ++i) {
    out.max_velocity[i] = std::max(l.max_velocity[i], 1.5 * std::abs(v_path[i]) / fraction);
  }
  return out;
}

void check_finite(const JointVector& q, const std::string& what) {
  for (int j = 0; j < kRobotJoints; ++j) {
    if (!std::isfinite(q[j])) {
      throw std::invalid_argument("trajectory: " + what + ", joint J" + std::to_string(j + 1) +
                                  " is not finite");
    }
  }
}

void check_limits_set(const JointLimits& l) {
  for (int j = 0; j < kRobotJoints; ++j) {
    if (!(l.max_velocity[j] > 0.0 && l.max_acceleration[j] > 0.0 && l.max_jerk[j] > 0.0) ||
        !std::isfinite(l.max_velocity[j] + l.max_acceleration[j] + l.max_jerk[j])) {
      throw std::invalid_argument(
          "trajectory: ShapingOptions::approach_limits of J" + std::to_string(j + 1) +
          " are not positive and finite; set them from the robot (RobotModel::limits)");
    }
  }
}

}  // namespace

double approach_duration(const JointVector& live, const JointVector& first,
                         const ShapingOptions& o) {
  check_limits_set(o.approach_limits);
  if (!(o.approach_fraction > 0.0 && o.approach_fraction <= 1.0)) {
    throw std::invalid_argument("trajectory: approach_fraction must be in (0, 1], got " +
                                std::to_string(o.approach_fraction));
  }
  // Minimum-jerk peaks for a rest-to-rest move of d in T:
  // |v| 1.875 d/T, |a| 5.7735 d/T², |j| 60 d/T³ (at the ends).
  double T = std::max(o.min_approach_s, 0.0);
  for (int j = 0; j < kRobotJoints; ++j) {
    const double d = std::abs(first[j] - live[j]);
    const double f = o.approach_fraction;
    T = std::max(T, 1.875 * d / (f * o.approach_limits.max_velocity[j]));
    T = std::max(T, std::sqrt(5.7735 * d / (f * o.approach_limits.max_acceleration[j])));
    T = std::max(T, std::cbrt(60.0 * d / (f * o.approach_limits.max_jerk[j])));
  }
  return std::max(T, o.approach_s);
}

JointTrajectory shape_trajectory(const JointVector& live, const std::vector<JointVector>& waypoints,
                                 const ShapingOptions& o) {
  if (waypoints.empty()) throw std::invalid_argument("trajectory: no waypoints to shape");
  if (!(o.cycle_s > 0.0) || !(o.waypoint_dt_s > 0.0) || o.cycle_s > o.waypoint_dt_s) {
    throw std::invalid_argument("trajectory: need 0 < cycle_s <= waypoint_dt_s, got cycle_s " +
                                std::to_string(o.cycle_s) + " s, waypoint_dt_s " +
                                std::to_string(o.waypoint_dt_s) + " s");
  }
  if (!(o.settle_s >= 0.0) || !std::isfinite(o.settle_s) || !(o.approach_s >= 0.0) ||
      !std::isfinite(o.approach_s)) {
    throw std::invalid_argument("trajectory: settle_s and approach_s must be finite and >= 0");
  }
  check_finite(live, "the live position");
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    check_finite(waypoints[i], "waypoint " + std::to_string(i));
  }
  const std::size_t n = waypoints.size();
  const double dt = o.waypoint_dt_s;
  const std::vector<JointVector>& w = waypoints;

  // Waypoint rates: central differences inside, one-sided at the ends.
  std::vector<JointVector> v(n, JointVector::Zero()), a(n, JointVector::Zero());
  for (std::size_t i = 1; i + 1 < n; ++i) {
    v[i] = (w[i + 1] - w[i - 1]) / (2.0 * dt);
    a[i] = (w[i + 1] - 2.0 * w[i] + w[i - 1]) / (dt * dt);
  }
  // The ends join the approach and stop segments with the path's velocity
  // (one-sided differences) and zero acceleration: reaching a non-zero
  // acceleration from rest cannot be done within rate limits in general.
  if (n >= 3) {
    v[0] = (-3.0 * w[0] + 4.0 * w[1] - w[2]) / (2.0 * dt);
    v[n - 1] = (3.0 * w[n - 1] - 4.0 * w[n - 2] + w[n - 3]) / (2.0 * dt);
  } else if (n == 2) {
    v[0] = v[1] = (w[1] - w[0]) / dt;
  }
  const JointVector zero = JointVector::Zero();
  const double rest_T = approach_duration(live, w[0], o);
  const double T_fit = fit_duration(
      rest_T, junction_limits(o.approach_limits, o.approach_fraction, v[0]), o.approach_fraction,
      [&](double T) { return Quintic::hermite(live, zero, zero, w[0], v[0], zero, T); },
      "approach");
  // Rounded up to whole cycles so that the path starts on a sample.
  const double T_app = std::ceil(T_fit / o.cycle_s - 1e-9) * o.cycle_s;
  const Quintic approach = Quintic::hermite(live, zero, zero, w[0], v[0], zero, T_app);
  std::vector<Quintic> segs;
  segs.reserve(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    segs.push_back(Quintic::hermite(w[i], v[i], a[i], w[i + 1], v[i + 1], a[i + 1], dt));
  }
  // Coming to rest from the path's last velocity: a smooth deceleration
  // stops v·T/2 further on.
  const bool moving_at_end = v[n - 1].cwiseAbs().maxCoeff() > 1e-9;
  const auto stop_segment = [&](double T) {
    return Quintic::hermite(w[n - 1], v[n - 1], zero, w[n - 1] + v[n - 1] * (T / 2.0), zero, zero,
                            T);
  };
  const double T_stop =
      moving_at_end
          ? std::ceil(fit_duration(
                          0.05, junction_limits(o.approach_limits, o.approach_fraction, v[n - 1]),
                          o.approach_fraction, stop_segment, "stop") /
                          o.cycle_s -
                      1e-9) *
                o.cycle_s
          : 0.0;
  const Quintic stop = stop_segment(std::max(T_stop, o.cycle_s));

  const double T_path = T_app + dt * double(n - 1);
  const double T_end = T_path + T_stop;
  const JointVector rest =
      moving_at_end ? stop.c[0] + stop.c[1] + stop.c[2] + stop.c[3] + stop.c[4] + stop.c[5]
                    : w[n - 1];
  const double total = T_end + o.settle_s;
  const auto samples = static_cast<std::size_t>(std::ceil(total / o.cycle_s - 1e-9)) + 1;

  JointTrajectory out;
  out.cycle_s = o.cycle_s;
  out.position.resize(samples);
  out.velocity.resize(samples);
  out.acceleration.resize(samples);
  for (std::size_t k = 0; k < samples; ++k) {
    const double t = double(k) * o.cycle_s;
    JointVector& p = out.position[k];
    if (t <= T_app) {
      approach.eval(t, p, out.velocity[k], out.acceleration[k]);
    } else if (t < T_path && !segs.empty()) {
      const double u = (t - T_app) / dt;
      const std::size_t i = std::min(static_cast<std::size_t>(u), segs.size() - 1);
      segs[i].eval(t - T_app - double(i) * dt, p, out.velocity[k], out.acceleration[k]);
    } else if (t < T_end) {
      stop.eval(t - T_path, p, out.velocity[k], out.acceleration[k]);
    } else {
      p = rest;
      out.velocity[k].setZero();
      out.acceleration[k].setZero();
    }
  }
  out.position.front() = live;
  out.velocity.front().setZero();
  out.acceleration.front().setZero();
  out.position.back() = rest;
  out.velocity.back().setZero();
  out.acceleration.back().setZero();
  out.waypoint_time.resize(n);
  out.waypoint_sample.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    out.waypoint_time[i] = T_app + dt * double(i);
    out.waypoint_sample[i] = std::min(
        samples - 1, static_cast<std::size_t>(std::lround(out.waypoint_time[i] / o.cycle_s)));
  }
  return out;
}

JointTrajectory time_scale(const JointTrajectory& tr, double factor) {
  if (!(factor >= 1.0) || !std::isfinite(factor)) {
    throw std::invalid_argument("trajectory: time-scale factor must be >= 1, got " +
                                std::to_string(factor));
  }
  if (tr.position.empty()) return tr;
  if (tr.velocity.size() != tr.size() || tr.acceleration.size() != tr.size()) {
    throw std::invalid_argument("trajectory: position, velocity and acceleration sizes differ");
  }
  const double dt = tr.cycle_s;
  const double D = tr.duration_s();
  const double D2 = D * factor;
  const auto samples = static_cast<std::size_t>(std::ceil(D2 / dt - 1e-9)) + 1;
  JointTrajectory out;
  out.cycle_s = dt;
  out.position.resize(samples);
  out.velocity.resize(samples);
  out.acceleration.resize(samples);
  for (std::size_t k = 0; k < samples; ++k) {
    const double t = std::min(double(k) * dt / factor, D);
    const std::size_t i =
        std::min(static_cast<std::size_t>(t / dt), tr.size() >= 2 ? tr.size() - 2 : 0);
    JointVector p, v, a;
    if (tr.size() == 1) {
      p = tr.position[0];
      v = tr.velocity[0];
      a = tr.acceleration[0];
    } else {
      const Quintic q =
          Quintic::hermite(tr.position[i], tr.velocity[i], tr.acceleration[i], tr.position[i + 1],
                           tr.velocity[i + 1], tr.acceleration[i + 1], dt);
      q.eval(t - double(i) * dt, p, v, a);
    }
    out.position[k] = p;
    out.velocity[k] = v / factor;
    out.acceleration[k] = a / (factor * factor);
  }
  out.position.front() = tr.position.front();
  out.position.back() = tr.position.back();
  out.waypoint_time.resize(tr.waypoint_time.size());
  out.waypoint_sample.resize(tr.waypoint_time.size());
  for (std::size_t i = 0; i < tr.waypoint_time.size(); ++i) {
    out.waypoint_time[i] = tr.waypoint_time[i] * factor;
    out.waypoint_sample[i] =
        std::min(samples - 1, static_cast<std::size_t>(std::lround(out.waypoint_time[i] / dt)));
  }
  return out;
}

}  // namespace freefloat::bridge
