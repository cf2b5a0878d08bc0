#include "freefloat/bridge/stream_client.hpp"

#include "freefloat/bridge/safety.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace freefloat::bridge {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
using Clock = std::chrono::steady_clock;

std::string fmt(double v, int precision = 6) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

}  // namespace

// One CSV row per packet, written through a large stdio buffer: fprintf
// into it allocates nothing per packet, and the file is flushed on close.
class StreamClient::Log {
 public:
  Log(const std::string& path, std::string robot) : robot_(std::move(robot)) {
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) {
      throw std::runtime_error("cannot write the packet log '" + path + "'");
    }
    std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
    std::fputs(
        "time_s,robot,direction,packet,version,sequence,status,last_data,axis,kind,value,"
        "j1,j2,j3,j4,j5,j6,j7,j8,j9\n",
        file_);
  }
  ~Log() {
    if (file_ != nullptr) std::fclose(file_);
  }
  Log(const Log&) = delete;
  Log& operator=(const Log&) = delete;

  void start_stop(bool sent, const char* packet, std::uint32_t version) {
    head(sent, packet, version);
    std::fputs(",,,,,,,,,,,,,,,\n", file_);  // 15 empty fields
  }
  void command(const CommandPacket& c) {
    head(true, "command", c.version);
    std::fprintf(file_, ",%u,,%u,,,,", c.sequence, unsigned{c.last_data});
    joints(c.target);
  }
  void status(const StatusPacket& s) {
    head(false, "status", s.version);
    std::fprintf(file_, ",%u,%u,,,,,", s.sequence, unsigned{s.status});
    joints(s.joint);
  }
  void limit_request(const LimitRequest& r) {
    head(true, "limit_request", r.version);
    std::fprintf(file_, ",,,,%u,%s,,,,,,,,,,\n", r.axis, to_string(r.kind));
  }
  void limit_reply(const LimitReply& r) {
    head(false, "limit_reply", r.version);
    std::fprintf(file_, ",,,,%u,%s,%.9g,,,,,,,,,\n", r.axis, to_string(r.kind),
                 static_cast<double>(r.value));
  }
  void flush() { std::fflush(file_); }

 private:
  void head(bool sent, const char* packet, std::uint32_t version) {
    const double t = std::chrono::duration<double>(Clock::now() - epoch_).count();
    std::fprintf(file_, "%.6f,%s,%s,%s,%u", t, robot_.c_str(), sent ? "sent" : "received", packet,
                 version);
  }
  void joints(const std::array<float, 9>& j) {
    for (std::size_t i = 0; i < 9; ++i) {
      std::fprintf(file_, i == 8 ? "%.9g\n" : "%.9g,", static_cast<double>(j[i]));
    }
  }
  std::FILE* file_ = nullptr;
  std::string robot_;
  Clock::time_point epoch_ = Clock::now();
};

StreamClient::StreamClient(UdpPeer robot, RobotModel model, StreamClientOptions options)
    : robot_(robot),
      model_(std::move(model)),
      options_(std::move(options)),
      limits_(model_.limits),
      socket_(options_.bind_host, 0) {
  if (!robot_.valid()) throw std::invalid_argument(options_.name + ": no robot address");
  if (options_.version < kMinProtocolVersion || options_.version > kMaxProtocolVersion) {
    throw std::invalid_argument(options_.name + ": protocol version " +
                                std::to_string(options_.version) + " (allowed 1..3)");
  }
  if (options_.cycle_s != 0.008 && options_.cycle_s != 0.004) {
    throw std::invalid_argument(options_.name + ": cycle " + fmt(options_.cycle_s * 1000) +
                                " ms (allowed 8 or 4 ms)");
  }
  if (options_.status_timeout.count() <= 0 || options_.connect_timeout.count() <= 0 ||
      options_.limit_request_attempts < 1) {
    throw std::invalid_argument(options_.name +
                                ": status_timeout, connect_timeout must be > 0 ms and "
                                "limit_request_attempts >= 1");
  }
  // Validates the model's limits and the margin up front (throws invalid_argument).
  (void)safety_limits(limits_, options_.safety_margin);
  if (!options_.log_csv.empty()) log_ = std::make_unique<Log>(options_.log_csv, options_.name);
}

StreamClient::~StreamClient() = default;

ProbeResult StreamClient::probe() {
  std::array<std::uint8_t, 256> buf{};
  while (socket_.receive(buf, std::chrono::microseconds(0))) {
  }  // stale packets of an earlier session
  ProbeResult result;
  if (options_.read_limits) {
    std::array<JointVector, 3> read;  // velocity, acceleration, jerk (deg units)
    const auto per_try = options_.connect_timeout / options_.limit_request_attempts;
    for (int axis = 1; axis <= kRobotJoints; ++axis) {
      for (std::uint32_t kind = 0; kind < 3; ++kind) {
        const LimitRequest req{options_.version, static_cast<std::uint32_t>(axis),
                               static_cast<LimitKind>(kind)};
        std::optional<float> value;
        for (int attempt = 0; attempt < options_.limit_request_attempts && !value; ++attempt) {
          socket_.send_to(robot_, encode(req));
          if (log_) log_->limit_request(req);
          const auto deadline = Clock::now() + per_try;
          while (!value && Clock::now() < deadline) {
            UdpPeer from;
            const auto n = socket_.receive(
                buf, std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now()),
                &from);
            if (!n || !(from == robot_) || *n > buf.size()) continue;
            try {
              const RobotPacket p = decode_robot_packet({buf.data(), *n});
              if (const auto* r = std::get_if<LimitReply>(&p)) {
                if (log_) log_->limit_reply(*r);
                if (r->axis == req.axis && r->kind == req.kind) value = r->value;
              }
            } catch (const ProtocolError& e) {
              throw std::runtime_error(options_.name + " (" + robot_.to_string() +
                                       "): invalid answer to a limit request: " + e.what());
            }
          }
        }
        if (!value) {
          throw std::runtime_error(
              options_.name + " (" + robot_.to_string() +
              ") did not answer the limit request for J" + std::to_string(axis) + " " +
              to_string(static_cast<LimitKind>(kind)) + " after " +
              std::to_string(options_.limit_request_attempts) +
              " attempts (is Stream Motion J519 enabled and the address right?)");
        }
        read[kind][axis - 1] = static_cast<double>(*value);
      }
    }
    limits_ = with_controller_limits(model_.limits, read[0], read[1], read[2]);
    result.limits_from_controller = true;
  }
  result.limits = limits_;

  socket_.send_to(robot_, encode(StartPacket{options_.version}));
  if (log_) log_->start_stop(true, "start", options_.version);
  const auto deadline = Clock::now() + options_.connect_timeout;
  bool got = false;
  while (!got && Clock::now() < deadline) {
    UdpPeer from;
    const auto n = socket_.receive(
        buf, std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now()), &from);
    if (!n || !(from == robot_) || *n > buf.size()) continue;
    try {
      const RobotPacket p = decode_robot_packet({buf.data(), *n});
      if (const auto* s = std::get_if<StatusPacket>(&p)) {
        if (log_) log_->status(*s);
        result.first_status = *s;
        WireJoints w{};
        std::copy(s->joint.begin(), s->joint.end(), w.begin());
        result.live = from_wire(w);
        got = true;
      }
    } catch (const ProtocolError& e) {
      socket_.send_to(robot_, encode(StopPacket{options_.version}));
      throw std::runtime_error(options_.name + " (" + robot_.to_string() +
                               "): invalid status: " + e.what());
    }
  }
  socket_.send_to(robot_, encode(StopPacket{options_.version}));
  if (log_) {
    log_->start_stop(true, "stop", options_.version);
    log_->flush();
  }
  if (!got) {
    throw std::runtime_error(options_.name + " (" + robot_.to_string() + "): no status within " +
                             std::to_string(options_.connect_timeout.count()) +
                             " ms after start (is the teach-pendant program running, inside IBGN "
                             "start, and the protocol version " +
                             std::to_string(options_.version) + " the controller's?)");
  }
  return result;
}

StreamReport StreamClient::stream(const JointTrajectory& traj) {
  if (traj.position.empty()) throw std::invalid_argument(options_.name + ": empty trajectory");
  if (std::fabs(traj.cycle_s - options_.cycle_s) > 1e-9) {
    throw std::invalid_argument(options_.name + ": the trajectory was shaped for a " +
                                fmt(traj.cycle_s * 1000) + " ms cycle, the client streams at " +
                                fmt(options_.cycle_s * 1000) + " ms");
  }
  const double dt = options_.cycle_s;
  const SafetyLimits lim = safety_limits(limits_, options_.safety_margin);
  if (abort_.load()) {
    StreamReport r;
    r.aborted = true;
    r.fault = options_.name + ": aborted on request before streaming began (nothing sent)";
    return r;
  }
  StreamReport report;
  const auto t0 = Clock::now();
  std::array<std::uint8_t, 256> buf{};
  while (socket_.receive(buf, std::chrono::microseconds(0))) {
  }

  auto send_stop = [&] {
    socket_.send_to(robot_, encode(StopPacket{options_.version}));
    if (log_) {
      log_->start_stop(true, "stop", options_.version);
      log_->flush();
    }
    report.duration_s = std::chrono::duration<double>(Clock::now() - t0).count();
  };
  auto fail = [&](const std::string& why) {
    report.ok = false;
    if (report.fault.empty()) report.fault = options_.name + ": " + why;
    send_stop();
    return report;
  };
  // Next status from the robot, or nullopt at the deadline. Malformed ones throw ProtocolError.
  auto next_status = [&](Clock::time_point deadline) -> std::optional<StatusPacket> {
    while (true) {
      const auto now = Clock::now();
      if (now >= deadline) return std::nullopt;
      UdpPeer from;
      const auto n = socket_.receive(
          buf, std::chrono::duration_cast<std::chrono::microseconds>(deadline - now), &from);
      if (!n || !(from == robot_)) continue;
      if (*n > buf.size()) throw ProtocolError("oversized packet from the robot");
      const RobotPacket p = decode_robot_packet({buf.data(), *n});
      if (const auto* s = std::get_if<StatusPacket>(&p)) {
        if (log_) log_->status(*s);
        ++report.statuses_received;
        if (s->version != options_.version) {
          throw ProtocolError("status version " + std::to_string(s->version) +
                              ", the session's is " + std::to_string(options_.version));
        }
        return *s;
      }
      if (log_) log_->limit_reply(std::get<LimitReply>(p));  // late; ignored
    }
  };

  socket_.send_to(robot_, encode(StartPacket{options_.version}));
  if (log_) log_->start_stop(true, "start", options_.version);

  // 1 + 5: the first status that says the controller takes commands.
  StatusPacket status;
  {
    const auto deadline = Clock::now() + options_.connect_timeout;
    bool ready = false;
    try {
      while (!ready) {
        const auto s = next_status(deadline);
        if (!s) break;
        status = *s;
        ready = s->has(kStatusReady | kStatusSysReady);
      }
    } catch (const ProtocolError& e) {
      return fail(std::string("invalid status: ") + e.what());
    }
    if (!ready) {
      return fail("no ready status within " + std::to_string(options_.connect_timeout.count()) +
                  " ms after start (status bits must include ready 0x01 and system ready 0x04; "
                  "is the teach-pendant program inside IBGN start?)");
    }
  }
  WireJoints w{};
  std::copy(status.joint.begin(), status.joint.end(), w.begin());
  const JointVector live = from_wire(w);
  report.live_at_start = live;
  report.last_feedback = live;
  report.last_command = live;
  {
    const JointVector d = (live - traj.position.front()).cwiseAbs() / kDeg;
    Eigen::Index worst = 0;
    if (d.maxCoeff(&worst) > options_.start_tolerance_deg) {
      return fail("the robot is not where the trajectory starts: J" + std::to_string(worst + 1) +
                  " is at " + fmt(live[worst] / kDeg) + " deg, the trajectory starts at " +
                  fmt(traj.position.front()[worst] / kDeg) + " deg (tolerance " +
                  fmt(options_.start_tolerance_deg) + " deg); plan again from the live position");
    }
  }

  CommandGuard guard(lim, dt, live);
  // Path parameter in samples; 1 sample per cycle while streaming normally,
  // slowed to 0 by the abort ramp.
  double tau = 0.0;
  double sent_tau = 0.0;  // path parameter of the last command sent
  const auto last_index = static_cast<double>(traj.size() - 1);
  bool ramping = false;
  double ramp_t = 0.0, ramp_T = 0.0, ramp_tau0 = 0.0;
  std::size_t next_sample = 0;

  auto sample_at = [&](double t) -> JointVector {
    t = std::clamp(t, 0.0, last_index);
    const auto i = static_cast<std::size_t>(std::floor(t));
    if (i + 1 >= traj.size()) return traj.position.back();
    const double u = t - static_cast<double>(i);
    const JointVector& p0 = traj.position[i];
    const JointVector& p1 = traj.position[i + 1];
    if (traj.velocity.size() != traj.size()) return p0 + u * (p1 - p0);
    // Cubic Hermite with the analytic velocities: the ramp stays smooth.
    const JointVector m0 = traj.velocity[i] * dt, m1 = traj.velocity[i + 1] * dt;
    const double u2 = u * u, u3 = u2 * u;
    return (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 +
           (u3 - u2) * m1;
  };
  auto begin_ramp = [&] {
    ramping = true;
    ramp_t = 0.0;
    ramp_tau0 = sent_tau;
    // Long enough that slowing from the current velocity stays well inside
    // the acceleration and jerk limits (min-jerk peaks: 1.875/T, 5.77/T^2).
    const auto k = std::min(static_cast<std::size_t>(sent_tau), traj.size() - 1);
    double T = options_.abort_ramp_s;
    if (traj.velocity.size() == traj.size()) {
      for (int j = 0; j < kRobotJoints; ++j) {
        const double v = std::fabs(traj.velocity[k][j]);
        T = std::max(T, 1.875 * v / (0.5 * lim.limits.max_acceleration[j]));
        T = std::max(T, std::sqrt(5.77 * v / (0.5 * lim.limits.max_jerk[j])));
      }
    }
    ramp_T = T;
  };

  while (true) {
    JointVector q;
    bool last = false;
    if (!ramping && abort_.load()) {
      report.aborted = true;
      report.fault = options_.name + ": aborted on request";
      begin_ramp();
    }
    if (ramping) {
      ramp_t += dt;
      // Path speed falls from 1 to 0 sample/cycle; its integral over the ramp is T/(2 dt).
      const double u = ramp_t / ramp_T;
      // Closed form: tau(t) = tau0 + (1/dt) * integral_0^t (1 - min_jerk(s/T)) ds.
      {
        const double uu = std::clamp(u, 0.0, 1.0);
        const double integral =
            ramp_T * (uu - (2.5 * std::pow(uu, 4) - 3.0 * std::pow(uu, 5) + std::pow(uu, 6)));
        tau = ramp_tau0 + integral / dt;
      }
      q = sample_at(tau);
      last = u >= 1.0 || tau >= last_index;
    } else {
      q = traj.position[next_sample];
      tau = static_cast<double>(next_sample);
      last = next_sample + 1 == traj.size();
    }
    try {
      guard.check(q);
    } catch (const SafetyError& e) {
      if (!ramping) {
        report.fault = options_.name + ": safety check refused sample " +
                       std::to_string(next_sample) + ": " + e.what();
        begin_ramp();
        continue;  // answer the same status with the first ramp command
      }
      report.fault += std::string("; the slow-down was refused too (") + e.what() +
                      "): stopped at the last safe command";
      return fail(report.fault);
    }
    CommandPacket c;
    c.version = options_.version;
    c.sequence = status.sequence;
    c.last_data = last ? 1 : 0;
    c.data_style = kDataStyleJoint;
    const WireJoints tw = to_wire(q);
    std::copy(tw.begin(), tw.end(), c.target.begin());
    socket_.send_to(robot_, encode(c));
    if (log_) log_->command(c);
    ++report.commands_sent;
    report.last_command = q;
    sent_tau = tau;
    if (!ramping) report.samples_streamed = ++next_sample;
    if (last) {
      send_stop();
      report.ok = report.fault.empty();
      return report;
    }
    // 4: the next status, exactly the next sequence, within the watchdog.
    std::optional<StatusPacket> s;
    try {
      s = next_status(Clock::now() + options_.status_timeout);
    } catch (const ProtocolError& e) {
      return fail(std::string("invalid status, streaming stopped: ") + e.what());
    }
    if (!s) {
      return fail("watchdog: no status for " + std::to_string(options_.status_timeout.count()) +
                  " ms after sequence " + std::to_string(status.sequence) +
                  "; streaming stopped, the robot holds its last commanded position");
    }
    if (s->sequence != status.sequence + 1) {
      return fail("sequence anomaly: status " + std::to_string(s->sequence) + " after " +
                  std::to_string(status.sequence) + " (expected " +
                  std::to_string(status.sequence + 1) + "); streaming stopped");
    }
    std::copy(s->joint.begin(), s->joint.end(), w.begin());
    report.last_feedback = from_wire(w);
    if (!s->has(kStatusReady | kStatusSysReady)) {
      return fail("the controller left the ready state (status bits 0x" +
                  [&] {
                    char hex[8];
                    std::snprintf(hex, sizeof hex, "%02x", unsigned{s->status});
                    return std::string(hex);
                  }() +
                  ") at sequence " + std::to_string(s->sequence) +
                  ": an alarm or the program ended; see the controller's alarm history");
    }
    status = *s;
  }
}

}  // namespace freefloat::bridge
