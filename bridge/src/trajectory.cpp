#include "freefloat/bridge/trajectory.hpp"
#include "freefloat/common/units.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>

namespace freefloat::bridge {
namespace {

// A stop planned to end at a range end ends this far inside it, so that
// rounding never puts the resting sample a hair outside.
constexpr double kStopClearanceRad = 1e-6;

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
    if (!(l.lower[j] < l.upper[j]) || !std::isfinite(l.lower[j]) || !std::isfinite(l.upper[j])) {
      throw std::invalid_argument(
          "trajectory: ShapingOptions::approach_limits of J" + std::to_string(j + 1) +
          " has no position range (lower must be < upper, both finite; the stop after the path "
          "is planned inside it); set them from the robot (RobotModel::limits)");
    }
  }
}

// The stop segment's duration per joint (whole cycles). Normally one for
// all joints: the shortest within approach_fraction of the limits. A joint
// that would run past its range end in that time stops sooner on its own:
// the longest whole-cycle duration that still ends inside the range,
// provided the joint stays within stop_fraction_max of its limits. Otherwise
// refused, naming the joint, the time and the values.
// stop_segment(v, T): the stop from the last waypoint at velocity v in T.
template <typename Make>
JointVector stop_durations(const JointVector& w_end, const JointVector& v_end, double t_end,
                           const ShapingOptions& o, Make stop_segment) {
  // Rates in the timeline as streamed (slowed by stop_time_scale) are the
  // ones that count: in the shaped timeline the limits grow by s, s², s³.
  const double sc = o.stop_time_scale;
  JointLimits l = o.approach_limits;
  l.max_velocity *= sc;
  l.max_acceleration *= sc * sc;
  l.max_jerk *= sc * sc * sc;
  const auto whole = [&](double T) { return std::ceil(T / o.cycle_s - 1e-9) * o.cycle_s; };
  const auto all = [&](double T) { return stop_segment(v_end, T); };
  const double t_min = 0.05 / sc;  // the shortest stop tried: 50 ms as streamed
  const double T_common = whole(fit_duration(t_min, junction_limits(l, o.approach_fraction, v_end),
                                             o.approach_fraction, all, "stop"));
  JointVector T = JointVector::Constant(T_common);
  const JointLimits hard = junction_limits(l, o.stop_fraction_max, v_end);
  for (int i = 0; i < kRobotJoints; ++i) {
    const double speed = std::abs(v_end[i]);
    if (speed <= 1e-12) continue;
    // A stop travels |v| T / 2. A joint already outside its range is the
    // safety layer's to refuse (it names the sample).
    const double room = v_end[i] > 0.0 ? l.upper[i] - w_end[i] : w_end[i] - l.lower[i];
    if (room < 0.0) continue;
    const double T_room = 2.0 * std::max(room - kStopClearanceRad, 0.0) / speed;
    if (T_common <= T_room) continue;
    JointVector only = JointVector::Zero();
    only[i] = v_end[i];
    const auto one = [&](double t) { return stop_segment(only, t); };
    const double T_fit = std::floor(T_room / o.cycle_s) * o.cycle_s;
    if (T_fit >= o.cycle_s && one(T_fit).within(hard, o.stop_fraction_max)) {
      T[i] = T_fit;
      continue;
    }
    const double T_quick = whole(fit_duration(t_min, hard, o.stop_fraction_max, one, "stop"));
    const bool up = v_end[i] > 0.0;
    char slowed[80] = "";
    if (sc > 1.0) std::snprintf(slowed, sizeof slowed, ", the path slowed %.3gx", sc);
    char buf[720];
    std::snprintf(buf, sizeof buf,
                  "trajectory: refused: J%d cannot come to rest inside its range after the last "
                  "waypoint (t = %.3f s%s): it arrives at %.3f deg moving at %.3f deg/s toward "
                  "its %s limit %.3f deg, %.3f deg away; the quickest stop within %.0f %% of its "
                  "acceleration and jerk limits takes %.3f s and would end at %.3f deg. End the "
                  "path elsewhere (--max-steps) or move the robot's base in the testbed file",
                  i + 1, t_end * sc, slowed, w_end[i] * common::kDegPerRad,
                  v_end[i] / sc * common::kDegPerRad, up ? "upper" : "lower",
                  (up ? l.upper[i] : l.lower[i]) * common::kDegPerRad, room * common::kDegPerRad,
                  100.0 * o.stop_fraction_max, T_quick * sc,
                  (w_end[i] + v_end[i] * T_quick / 2.0) * common::kDegPerRad);
    throw ShapingRefused(buf);
  }
  return T;
}

}  // namespace

double approach_duration(const JointVector& live, const JointVector& first,
                         const ShapingOptions& o) {
  check_limits_set(o.approach_limits);
  if (!(o.approach_fraction > 0.0 && o.approach_fraction <= 1.0)) {
    throw std::invalid_argument("trajectory: approach_fraction must be in (0, 1], got " +
                                std::to_string(o.approach_fraction));
  }
  if (!(o.stop_time_scale >= 1.0) || !std::isfinite(o.stop_time_scale)) {
    throw std::invalid_argument("trajectory: stop_time_scale must be finite and >= 1, got " +
                                std::to_string(o.stop_time_scale));
  }
  if (!(o.stop_fraction_max >= o.approach_fraction && o.stop_fraction_max <= 1.0)) {
    throw std::invalid_argument(
        "trajectory: stop_fraction_max must be in [approach_fraction, 1], "
        "got " +
        std::to_string(o.stop_fraction_max));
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
  // stops v·T/2 further on (monotonically: v(s) = v0 (1-s)^2 (1+2s)).
  const bool moving_at_end = v[n - 1].cwiseAbs().maxCoeff() > 1e-9;
  const auto stop_segment = [&](const JointVector& v_end, double T) {
    return Quintic::hermite(w[n - 1], v_end, zero, w[n - 1] + v_end * (T / 2.0), zero, zero, T);
  };
  const double T_path = T_app + dt * double(n - 1);
  // Per joint (a joint near its range end may stop sooner than the others);
  // evaluated past its own end, a joint's stop holds its rest position.
  const JointVector T_stops = moving_at_end
                                  ? stop_durations(w[n - 1], v[n - 1], T_path, o, stop_segment)
                                  : JointVector::Zero();
  std::array<Quintic, kRobotJoints> stop;
  JointVector rest = w[n - 1];
  for (int i = 0; i < kRobotJoints; ++i) {
    stop[static_cast<std::size_t>(i)] = stop_segment(v[n - 1], std::max(T_stops[i], o.cycle_s));
    if (moving_at_end) rest[i] = w[n - 1][i] + v[n - 1][i] * (T_stops[i] / 2.0);
  }
  const double T_stop = T_stops.maxCoeff();
  const double T_end = T_path + T_stop;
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
      JointVector pj, vj, aj;
      for (int i = 0; i < kRobotJoints; ++i) {
        stop[static_cast<std::size_t>(i)].eval(t - T_path, pj, vj, aj);
        p[i] = pj[i];
        out.velocity[k][i] = vj[i];
        out.acceleration[k][i] = aj[i];
      }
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
