#include "freefloat/bridge/stream_client.hpp"

#include "freefloat/bridge/safety.hpp"
#include "freefloat/common/units.hpp"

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

// One stream() call: the report it fills, the path parameter, the abort
// ramp, and the protocol steps (testbed.md "What a safe client does").
class StreamClient::Session {
 public:
  Session(StreamClient& client, const JointTrajectory& traj)
      : c_(client),
        o_(client.options_),
        traj_(traj),
        dt_(o_.cycle_s),
        lim_(safety_limits(client.limits_, o_.safety_margin)),
        last_index_(static_cast<double>(traj.size() - 1)) {}

  StreamReport run();

 private:
  StreamReport fail(const std::string& why);
  void send_stop();
  std::optional<StatusPacket> next_status(Clock::time_point deadline);
  std::optional<std::string> await_ready();
  std::optional<std::string> check_start(const JointVector& live) const;
  JointVector sample_at(double t) const;
  void begin_ramp();
  JointVector next_position(bool& last);
  void send_command(const JointVector& q, bool last);
  std::optional<std::string> await_next_status();

  StreamClient& c_;
  const StreamClientOptions& o_;
  const JointTrajectory& traj_;
  const double dt_;
  const SafetyLimits lim_;
  const double last_index_;
  StreamReport report_;
  const Clock::time_point t0_ = Clock::now();
  std::array<std::uint8_t, 256> buf_{};
  StatusPacket status_;
  // Path parameter in samples; 1 sample per cycle while streaming normally,
  // slowed to 0 by the abort ramp.
  double tau_ = 0.0;
  double sent_tau_ = 0.0;  // path parameter of the last command sent
  bool ramping_ = false;
  double ramp_t_ = 0.0, ramp_T_ = 0.0, ramp_tau0_ = 0.0;
  std::size_t next_sample_ = 0;
};

void StreamClient::Session::send_stop() {
  c_.socket_.send_to(c_.robot_, encode(StopPacket{o_.version}));
  if (c_.log_) {
    c_.log_->start_stop(true, "stop", o_.version);
    c_.log_->flush();
  }
  report_.duration_s = std::chrono::duration<double>(Clock::now() - t0_).count();
}

StreamReport StreamClient::Session::fail(const std::string& why) {
  report_.ok = false;
  if (report_.fault.empty()) report_.fault = o_.name + ": " + why;
  send_stop();
  return report_;
}

// Next status from the robot, or nullopt at the deadline. Malformed ones throw ProtocolError.
std::optional<StatusPacket> StreamClient::Session::next_status(Clock::time_point deadline) {
  while (true) {
    const auto now = Clock::now();
    if (now >= deadline) return std::nullopt;
    UdpPeer from;
    const auto n = c_.socket_.receive(
        buf_, std::chrono::duration_cast<std::chrono::microseconds>(deadline - now), &from);
    if (!n || !(from == c_.robot_)) continue;
    if (*n > buf_.size()) throw ProtocolError("oversized packet from the robot");
    const RobotPacket p = decode_robot_packet({buf_.data(), *n});
    if (const auto* s = std::get_if<StatusPacket>(&p)) {
      if (c_.log_) c_.log_->status(*s);
      ++report_.statuses_received;
      if (s->version != o_.version) {
        throw ProtocolError("status version " + std::to_string(s->version) + ", the session's is " +
                            std::to_string(o_.version));
      }
      return *s;
    }
    if (c_.log_) c_.log_->limit_reply(std::get<LimitReply>(p));  // late; ignored
  }
}

// 1 + 5: the first status that says the controller takes commands; the
// reason to stop otherwise.
std::optional<std::string> StreamClient::Session::await_ready() {
  const auto deadline = Clock::now() + o_.connect_timeout;
  try {
    while (const auto s = next_status(deadline)) {
      status_ = *s;
      if (s->has(kStatusReady | kStatusSysReady)) return std::nullopt;
    }
  } catch (const ProtocolError& e) {
    return std::string("invalid status: ") + e.what();
  }
  return "no ready status within " + std::to_string(o_.connect_timeout.count()) +
         " ms after start (status bits must include ready 0x01 and system ready 0x04; "
         "is the teach-pendant program inside IBGN start?)";
}

// Never from an assumed position: the live joints must be the trajectory's start.
std::optional<std::string> StreamClient::Session::check_start(const JointVector& live) const {
  const JointVector d = (live - traj_.position.front()).cwiseAbs() / common::kRadPerDeg;
  Eigen::Index worst = 0;
  if (d.maxCoeff(&worst) <= o_.start_tolerance_deg) return std::nullopt;
  return "the robot is not where the trajectory starts: J" + std::to_string(worst + 1) + " is at " +
         fmt(live[worst] / common::kRadPerDeg) + " deg, the trajectory starts at " +
         fmt(traj_.position.front()[worst] / common::kRadPerDeg) + " deg (tolerance " +
         fmt(o_.start_tolerance_deg) + " deg); plan again from the live position";
}

JointVector StreamClient::Session::sample_at(double t) const {
  t = std::clamp(t, 0.0, last_index_);
  const auto i = static_cast<std::size_t>(std::floor(t));
  if (i + 1 >= traj_.size()) return traj_.position.back();
  const double u = t - static_cast<double>(i);
  const JointVector& p0 = traj_.position[i];
  const JointVector& p1 = traj_.position[i + 1];
  if (traj_.velocity.size() != traj_.size()) return p0 + u * (p1 - p0);
  // Cubic Hermite with the analytic velocities: the ramp stays smooth.
  const JointVector m0 = traj_.velocity[i] * dt_, m1 = traj_.velocity[i + 1] * dt_;
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 +
         (u3 - u2) * m1;
}

void StreamClient::Session::begin_ramp() {
  ramping_ = true;
  ramp_t_ = 0.0;
  ramp_tau0_ = sent_tau_;
  // Long enough that slowing from the current velocity stays well inside
  // the acceleration and jerk limits (min-jerk peaks: 1.875/T, 5.77/T^2).
  const auto k = std::min(static_cast<std::size_t>(sent_tau_), traj_.size() - 1);
  double T = o_.abort_ramp_s;
  if (traj_.velocity.size() == traj_.size()) {
    for (int j = 0; j < kRobotJoints; ++j) {
      const double v = std::fabs(traj_.velocity[k][j]);
      T = std::max(T, 1.875 * v / (0.5 * lim_.limits.max_acceleration[j]));
      T = std::max(T, std::sqrt(5.77 * v / (0.5 * lim_.limits.max_jerk[j])));
    }
  }
  ramp_T_ = T;
}

// The next sample, or on the abort ramp the path slowed to rest; `last`
// when it ends the stream.
JointVector StreamClient::Session::next_position(bool& last) {
  if (!ramping_) {
    tau_ = static_cast<double>(next_sample_);
    last = next_sample_ + 1 == traj_.size();
    return traj_.position[next_sample_];
  }
  ramp_t_ += dt_;
  // Path speed falls from 1 to 0 sample/cycle; its integral over the ramp is T/(2 dt).
  // Closed form: tau(t) = tau0 + (1/dt) * integral_0^t (1 - min_jerk(s/T)) ds.
  const double u = ramp_t_ / ramp_T_;
  const double uu = std::clamp(u, 0.0, 1.0);
  const double integral =
      ramp_T_ * (uu - (2.5 * std::pow(uu, 4) - 3.0 * std::pow(uu, 5) + std::pow(uu, 6)));
  tau_ = ramp_tau0_ + integral / dt_;
  last = u >= 1.0 || tau_ >= last_index_;
  return sample_at(tau_);
}

// 3: exactly one command per status, echoing its sequence.
void StreamClient::Session::send_command(const JointVector& q, bool last) {
  CommandPacket cmd;
  cmd.version = o_.version;
  cmd.sequence = status_.sequence;
  cmd.last_data = last ? 1 : 0;
  cmd.data_style = kDataStyleJoint;
  const WireJoints tw = to_wire(q);
  std::copy(tw.begin(), tw.end(), cmd.target.begin());
  c_.socket_.send_to(c_.robot_, encode(cmd));
  if (c_.log_) c_.log_->command(cmd);
  ++report_.commands_sent;
  report_.last_command = q;
  sent_tau_ = tau_;
  if (!ramping_) report_.samples_streamed = ++next_sample_;
}

// 4: the next status, exactly the next sequence, within the watchdog, still
// ready; the reason to stop otherwise.
std::optional<std::string> StreamClient::Session::await_next_status() {
  std::optional<StatusPacket> s;
  try {
    s = next_status(Clock::now() + o_.status_timeout);
  } catch (const ProtocolError& e) {
    return std::string("invalid status, streaming stopped: ") + e.what();
  }
  if (!s) {
    return "watchdog: no status for " + std::to_string(o_.status_timeout.count()) +
           " ms after sequence " + std::to_string(status_.sequence) +
           "; streaming stopped, the robot holds its last commanded position";
  }
  if (s->sequence != status_.sequence + 1) {
    return "sequence anomaly: status " + std::to_string(s->sequence) + " after " +
           std::to_string(status_.sequence) + " (expected " + std::to_string(status_.sequence + 1) +
           "); streaming stopped";
  }
  WireJoints w{};
  std::copy(s->joint.begin(), s->joint.end(), w.begin());
  report_.last_feedback = from_wire(w);
  if (!s->has(kStatusReady | kStatusSysReady)) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "%02x", unsigned{s->status});
    return "the controller left the ready state (status bits 0x" + std::string(hex) +
           ") at sequence " + std::to_string(s->sequence) +
           ": an alarm or the program ended; see the controller's alarm history";
  }
  status_ = *s;
  return std::nullopt;
}

StreamReport StreamClient::Session::run() {
  while (c_.socket_.receive(buf_, std::chrono::microseconds(0))) {
  }
  c_.socket_.send_to(c_.robot_, encode(StartPacket{o_.version}));
  if (c_.log_) c_.log_->start_stop(true, "start", o_.version);
  if (const auto why = await_ready()) return fail(*why);
  WireJoints w{};
  std::copy(status_.joint.begin(), status_.joint.end(), w.begin());
  const JointVector live = from_wire(w);
  report_.live_at_start = live;
  report_.last_feedback = live;
  report_.last_command = live;
  if (const auto why = check_start(live)) return fail(*why);

  CommandGuard guard(lim_, dt_, live);
  while (true) {
    if (!ramping_ && c_.abort_.load()) {
      report_.aborted = true;
      report_.fault = o_.name + ": aborted on request";
      begin_ramp();
    }
    bool last = false;
    const JointVector q = next_position(last);
    try {
      guard.check(q);
    } catch (const SafetyError& e) {
      if (!ramping_) {
        report_.fault = o_.name + ": safety check refused sample " + std::to_string(next_sample_) +
                        ": " + e.what();
        begin_ramp();
        continue;  // answer the same status with the first ramp command
      }
      report_.fault += std::string("; the slow-down was refused too (") + e.what() +
                       "): stopped at the last safe command";
      return fail(report_.fault);
    }
    send_command(q, last);
    if (last) {
      send_stop();
      report_.ok = report_.fault.empty();
      return report_;
    }
    if (const auto why = await_next_status()) return fail(*why);
  }
}

StreamReport StreamClient::stream(const JointTrajectory& traj) {
  if (traj.position.empty()) throw std::invalid_argument(options_.name + ": empty trajectory");
  if (std::fabs(traj.cycle_s - options_.cycle_s) > 1e-9) {
    throw std::invalid_argument(options_.name + ": the trajectory was shaped for a " +
                                fmt(traj.cycle_s * 1000) + " ms cycle, the client streams at " +
                                fmt(options_.cycle_s * 1000) + " ms");
  }
  if (abort_.load()) {
    StreamReport r;
    r.aborted = true;
    r.fault = options_.name + ": aborted on request before streaming began (nothing sent)";
    return r;
  }
  return Session(*this, traj).run();
}

}  // namespace freefloat::bridge
