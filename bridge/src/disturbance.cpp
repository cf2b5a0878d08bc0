#include "freefloat/bridge/disturbance.hpp"

#include "csv_text.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace freefloat::bridge {

namespace {

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

void validate_step(double step_s);
void validate_body(const TargetBody& body);

void validate(const std::vector<TimedReading>& readings, const TargetBody& body,
              const DisturbanceOptions& o) {
  if (readings.empty()) throw std::invalid_argument("target motion: no readings");
  for (std::size_t i = 0; i < readings.size(); ++i) {
    const double t = readings[i].t;
    if (!std::isfinite(t))
      throw std::invalid_argument("target motion: reading " + std::to_string(i) +
                                  " has no finite time (t_s)");
    if (i > 0 && !(t > readings[i - 1].t))
      throw std::invalid_argument("target motion: reading " + std::to_string(i) + " at t " +
                                  std::to_string(t) + " s does not follow the one before");
  }
  validate_body(body);
  validate_step(o.step_s);
  if (!(o.compensation_delay_s >= 0.0) || !std::isfinite(o.compensation_delay_s))
    throw std::invalid_argument("target motion: the compensation delay must be >= 0 s");
  if (!(o.output_every_s >= o.step_s && o.output_every_s <= 10.0))
    throw std::invalid_argument(
        "target motion: the output interval must be at least the integration step and at most "
        "10 s");
  if (!(o.force_deadband_n >= 0.0) || !(o.moment_deadband_nm >= 0.0))
    throw std::invalid_argument("target motion: deadbands must be >= 0");
}

void validate_step(double step_s) {
  if (!(step_s > 0.0 && step_s <= 0.1))
    throw std::invalid_argument("target motion: the integration step must be in (0, 0.1] s");
}

void validate_body(const TargetBody& body) {
  if (!(body.mass > 0.0) || !std::isfinite(body.mass))
    throw std::invalid_argument("target motion: the target's mass must be > 0 kg, got " +
                                std::to_string(body.mass));
  const Eigen::Matrix3d& I = body.inertia;
  const Eigen::LLT<Eigen::Matrix3d> llt(I);
  if (!I.allFinite() || !I.isApprox(I.transpose(), 1e-9) || llt.info() != Eigen::Success)
    throw std::invalid_argument(
        "target motion: the target's inertia must be a symmetric positive definite matrix "
        "(kg·m², about its centre of gravity)");
  if (!finite(body.position) || !finite(body.velocity) || !finite(body.angular_velocity) ||
      !body.orientation.coeffs().allFinite() || body.orientation.norm() < 0.5)
    throw std::invalid_argument(
        "target motion: the target's initial position, orientation (a unit quaternion), velocity "
        "and angular velocity must be finite");
}

// exp of a rotation vector (rad) as a unit quaternion.
Eigen::Quaterniond exp_rotation(const Eigen::Vector3d& phi) {
  const double angle = phi.norm();
  if (angle < 1e-12) return Eigen::Quaterniond(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z());
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, phi / angle));
}

// One integration step of `dt` under a push held over it: translation
// exact, rotation by Euler's equations with a midpoint rate.
void advance(MotionSample& state, const Push& push, const TargetBody& body,
             const Eigen::Matrix3d& inverse_inertia, double dt) {
  const Eigen::Vector3d a = push.force_lab / body.mass;
  state.position += state.velocity * dt + 0.5 * a * dt * dt;
  state.velocity += a * dt;
  const Eigen::Vector3d& w = state.angular_velocity;
  const Eigen::Vector3d w_dot = inverse_inertia * (push.moment_body - w.cross(body.inertia * w));
  const Eigen::Vector3d w_mid = w + 0.5 * dt * w_dot;
  state.orientation = (state.orientation * exp_rotation(w_mid * dt)).normalized();
  state.angular_velocity += w_dot * dt;
  state.force = push.force_lab;
  state.moment = push.moment_body;
}

MotionSample initial_state(const TargetBody& body, double t0) {
  MotionSample state;
  state.t = t0;
  state.position = body.position;
  state.orientation = body.orientation.normalized();
  state.velocity = body.velocity;
  state.angular_velocity = body.angular_velocity;
  return state;
}

}  // namespace

Push push_of(const GravityReading& reading, const Payload& payload,
             const DisturbanceOptions& options) {
  const ContactWrench c = contact_wrench(reading, payload);
  Push p;
  if (c.force.norm() > options.force_deadband_n)
    p.force_lab = reading.R_sensor_from_inertial.transpose() * c.force;
  const Eigen::Vector3d about_cog = c.moment - payload.cog.cross(c.force);
  if (about_cog.norm() > options.moment_deadband_nm) p.moment_body = about_cog;
  return p;
}

std::vector<MotionSample> target_motion(const std::vector<TimedReading>& readings,
                                        const Payload& payload, const TargetBody& body,
                                        const DisturbanceOptions& options) {
  validate(readings, body, options);
  std::vector<Push> pushes;
  pushes.reserve(readings.size());
  for (const TimedReading& r : readings) pushes.push_back(push_of(r.reading, payload, options));

  const double t0 = readings.front().t;
  const double t_end = readings.back().t + options.compensation_delay_s;
  const double h = options.step_s;
  const Eigen::Matrix3d inverse_inertia = body.inertia.inverse();
  MotionSample state = initial_state(body, t0);

  std::vector<MotionSample> out;
  out.push_back(state);
  std::size_t acting = 0;  // readings[acting - 1] is the push in force (0: none yet)
  const long steps = std::lround(std::ceil((t_end - t0) / h - 1e-9));
  const long per_output = std::max(1L, std::lround(options.output_every_s / h));
  for (long n = 0; n < steps; ++n) {
    const double t = t0 + static_cast<double>(n) * h;
    // The push read at t_k acts from t_k + t_gc on.
    while (acting < readings.size() &&
           readings[acting].t + options.compensation_delay_s <= t + 1e-12)
      ++acting;
    const Push none{};
    const Push& push = acting == 0 ? none : pushes[acting - 1];
    const double dt = std::min(h, t_end - t);
    advance(state, push, body, inverse_inertia, dt);
    state.t = t + dt;
    if ((n + 1) % per_output == 0 || n + 1 == steps) out.push_back(state);
  }
  return out;
}

Eigen::Vector3d wpr_deg(const Eigen::Quaterniond& lab_from_body) {
  // Rz(r) Ry(p) Rx(w): Eigen's eulerAngles(2, 1, 0) gives (r, p, w).
  const Eigen::Vector3d zyx = lab_from_body.toRotationMatrix().eulerAngles(2, 1, 0);
  constexpr double kDeg = 180.0 / std::numbers::pi;
  return Eigen::Vector3d(zyx[2], zyx[1], zyx[0]) * kDeg;
}

std::string motion_csv(const std::vector<MotionSample>& motion) {
  std::ostringstream os;
  os << "t_s,x_m,y_m,z_m,w_deg,p_deg,r_deg,vx_m_s,vy_m_s,vz_m_s,wx_rad_s,wy_rad_s,wz_rad_s,fx_n,"
        "fy_n,fz_n\n";
  os << std::setprecision(9);
  for (const MotionSample& s : motion) {
    const Eigen::Vector3d wpr = wpr_deg(s.orientation);
    os << s.t << ',' << s.position.x() << ',' << s.position.y() << ',' << s.position.z() << ','
       << wpr.x() << ',' << wpr.y() << ',' << wpr.z() << ',' << s.velocity.x() << ','
       << s.velocity.y() << ',' << s.velocity.z() << ',' << s.angular_velocity.x() << ','
       << s.angular_velocity.y() << ',' << s.angular_velocity.z() << ',' << s.force.x() << ','
       << s.force.y() << ',' << s.force.z() << '\n';
  }
  return os.str();
}

namespace {

// The columns of MOTION.csv in motion_csv's order; the first seven are required.
constexpr std::array<std::string_view, 16> kMotionColumns = {
    "t_s",    "x_m",    "y_m",      "z_m",      "w_deg",    "p_deg", "r_deg", "vx_m_s",
    "vy_m_s", "vz_m_s", "wx_rad_s", "wy_rad_s", "wz_rad_s", "fx_n",  "fy_n",  "fz_n"};
constexpr std::size_t kRequiredMotionColumns = 7;

}  // namespace

std::vector<MotionSample> parse_motion_csv(std::string_view text, std::string_view source) {
  std::istringstream in{std::string(text)};
  std::string raw;
  int line_no = 0;
  std::vector<std::size_t> column_of_field;
  std::vector<MotionSample> motion;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string line = csv::trim(raw);
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> fields = csv::split(line);
    if (column_of_field.empty()) {
      std::array<bool, kMotionColumns.size()> seen{};
      for (const std::string& name : fields) {
        const auto at = std::find(kMotionColumns.begin(), kMotionColumns.end(), name);
        if (at == kMotionColumns.end()) {
          csv::fail(source, line_no,
                    "unknown column '" + name +
                        "' (a motion file has t_s, x_m, y_m, z_m, w_deg, p_deg, r_deg and "
                        "optionally the velocity, rate and force columns of bridge "
                        "disturbance --out)");
        }
        const auto column = static_cast<std::size_t>(at - kMotionColumns.begin());
        if (seen[column]) csv::fail(source, line_no, "column '" + name + "' appears twice");
        seen[column] = true;
        column_of_field.push_back(column);
      }
      for (std::size_t c = 0; c < kRequiredMotionColumns; ++c) {
        if (!seen[c]) {
          csv::fail(source, line_no, "the header has no column " + std::string(kMotionColumns[c]));
        }
      }
      continue;
    }
    if (fields.size() != column_of_field.size()) {
      csv::fail(source, line_no,
                std::to_string(fields.size()) + " fields, the header names " +
                    std::to_string(column_of_field.size()));
    }
    std::array<double, kMotionColumns.size()> v{};
    for (std::size_t f = 0; f < fields.size(); ++f) {
      const std::string& s = fields[f];
      double x = 0.0;
      const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
      if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(x)) {
        csv::fail(source, line_no,
                  std::string(kMotionColumns[column_of_field[f]]) + " is '" + s +
                      "', not a finite number");
      }
      v[column_of_field[f]] = x;
    }
    if (!motion.empty() && !(v[0] > motion.back().t)) {
      std::ostringstream m;
      m << "t_s " << v[0] << " does not follow " << motion.back().t
        << " (the times of a motion must increase from line to line)";
      csv::fail(source, line_no, m.str());
    }
    MotionSample sample;
    sample.t = v[0];
    sample.position = Eigen::Vector3d(v[1], v[2], v[3]);
    sample.orientation = Eigen::Quaterniond(sensor_from_lab(v[4], v[5], v[6]).transpose());
    sample.velocity = Eigen::Vector3d(v[7], v[8], v[9]);
    sample.angular_velocity = Eigen::Vector3d(v[10], v[11], v[12]);
    sample.force = Eigen::Vector3d(v[13], v[14], v[15]);
    motion.push_back(sample);
  }
  if (column_of_field.empty()) csv::fail(source, line_no, "no header line (and no samples)");
  if (motion.empty()) csv::fail(source, line_no, "a header but no samples");
  return motion;
}

std::vector<MotionSample> read_motion_csv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open the motion file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_motion_csv(text.str(), path);
}

Eigen::Isometry3d motion_pose_at(const std::vector<MotionSample>& motion, double t) {
  if (motion.empty()) throw std::invalid_argument("motion_pose_at: an empty motion");
  const auto pose = [](const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = p;
    return T;
  };
  if (!(t > motion.front().t)) return pose(motion.front().position, motion.front().orientation);
  if (!(t < motion.back().t)) return pose(motion.back().position, motion.back().orientation);
  const auto next = std::upper_bound(motion.begin(), motion.end(), t,
                                     [](double time, const MotionSample& s) { return time < s.t; });
  const MotionSample& b = *next;
  const MotionSample& a = *(next - 1);
  const double s = (t - a.t) / (b.t - a.t);
  return pose((1.0 - s) * a.position + s * b.position, a.orientation.slerp(s, b.orientation));
}

std::vector<MotionSample> scripted_motion(const TargetBody& body,
                                          const std::vector<ScriptedPush>& pushes,
                                          double duration_s, double step_s) {
  validate_body(body);
  validate_step(step_s);
  if (!(duration_s > 0.0 && duration_s <= 3600.0))
    throw std::invalid_argument("scripted push: the duration must be in (0, 3600] s");
  for (std::size_t i = 0; i < pushes.size(); ++i) {
    const ScriptedPush& p = pushes[i];
    if (!std::isfinite(p.start_s) || !std::isfinite(p.end_s) || !(p.end_s > p.start_s) ||
        p.start_s < 0.0 || !finite(p.force_lab) || !finite(p.moment_body))
      throw std::invalid_argument("scripted push " + std::to_string(i) +
                                  ": needs 0 <= start < end and a finite force and moment");
  }
  const Eigen::Matrix3d inverse_inertia = body.inertia.inverse();
  MotionSample state = initial_state(body, 0.0);
  std::vector<MotionSample> out{state};
  const long steps = std::lround(std::ceil(duration_s / step_s - 1e-9));
  for (long n = 0; n < steps; ++n) {
    const double t = static_cast<double>(n) * step_s;
    const double dt = std::min(step_s, duration_s - t);
    Push push;
    for (const ScriptedPush& p : pushes) {
      if (t + 1e-12 >= p.start_s && t + 1e-12 < p.end_s) {
        push.force_lab += p.force_lab;
        push.moment_body += p.moment_body;
      }
    }
    advance(state, push, body, inverse_inertia, dt);
    state.t = t + dt;
    out.push_back(state);
  }
  return out;
}

std::vector<TimedReading> readings_of(const std::vector<MotionSample>& motion,
                                      const Payload& payload, double rate_hz) {
  if (motion.empty()) throw std::invalid_argument("readings_of: an empty motion");
  if (!(rate_hz > 0.0 && rate_hz <= 10000.0))
    throw std::invalid_argument("simulated readings: the rate must be in (0, 10000] Hz");
  std::vector<TimedReading> out;
  const double t0 = motion.front().t;
  const double period = 1.0 / rate_hz;
  std::size_t at = 0;
  for (long k = 0;; ++k) {
    const double t = t0 + static_cast<double>(k) * period;
    if (t > motion.back().t + 1e-9) break;
    while (at + 1 < motion.size() && motion[at + 1].t <= t + 1e-9) ++at;
    const MotionSample& s = motion[at];
    GravityReading r;
    r.R_sensor_from_inertial = s.orientation.toRotationMatrix().transpose();
    r.wrench = gravity_wrench(payload, r.R_sensor_from_inertial);
    // The push acting over the step that starts here: its force through
    // the centre of gravity, in the sensor's axes, and its moment about it.
    const MotionSample& acting = at + 1 < motion.size() ? motion[at + 1] : s;
    const Eigen::Vector3d f = r.R_sensor_from_inertial * acting.force;
    r.wrench.force += f;
    r.wrench.moment += payload.cog.cross(f) + acting.moment;
    out.push_back({.t = t, .reading = r});
  }
  return out;
}

std::string readings_csv(const std::vector<TimedReading>& readings) {
  std::ostringstream os;
  os << "t_s,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm\n" << std::setprecision(12);
  for (const TimedReading& r : readings) {
    const Eigen::Vector3d wpr =
        wpr_deg(Eigen::Quaterniond(r.reading.R_sensor_from_inertial.transpose()));
    const Wrench& w = r.reading.wrench;
    os << r.t << ',' << wpr.x() << ',' << wpr.y() << ',' << wpr.z() << ',' << w.force.x() << ','
       << w.force.y() << ',' << w.force.z() << ',' << w.moment.x() << ',' << w.moment.y() << ','
       << w.moment.z() << '\n';
  }
  return os.str();
}

}  // namespace freefloat::bridge
