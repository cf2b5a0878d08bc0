#include "freefloat/bridge/robot_sim.hpp"

#include "csv_text.hpp"

#include "freefloat/bridge/kinematics.hpp"
#include "freefloat/bridge/udp_socket.hpp"
#include "freefloat/common/config.hpp"
#include "freefloat/common/units.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace freefloat::bridge {
namespace {

using Clock = std::chrono::steady_clock;

// The wire carries float32 degrees: a controller differencing them sees the
// rounding as well as the motion. Per axis, the largest rounding error (one
// ulp, conservatively) of the URDF-convention value rebuilt from the wire (J3
// adds J2's).
JointVector wire_rounding_deg(const WireJoints& w) {
  JointVector e;
  for (int i = 0; i < kRobotJoints; ++i) {
    const float a = std::fabs(w[static_cast<std::size_t>(i)]);
    e[i] = static_cast<double>(std::nextafter(a, INFINITY) - a);
  }
  e[2] += e[1];
  return e;
}

// Not "J" + to_string(): GCC 12 warns falsely on that (-Wrestrict, PR105329).
std::string joint_name(int i) { return std::string("J").append(std::to_string(i + 1)); }

}  // namespace

const char* to_string(SimState s) {
  switch (s) {
    case SimState::kIdle:
      return "idle";
    case SimState::kWaiting:
      return "waiting";
    case SimState::kStreaming:
      return "streaming";
    case SimState::kFinished:
      return "finished";
    case SimState::kAlarm:
      return "alarm";
  }
  return "unknown";
}

RobotSimOptions load_robot_sim_options(const std::string& path) {
  const common::ConfigMap map = common::ConfigMap::parse_file(path);
  RobotSimOptions o;
  const std::string model = map.required_string("robot_model");
  std::filesystem::path model_path(model);
  if (model_path.is_relative()) model_path = std::filesystem::path(path).parent_path() / model_path;
  o.model = load_robot_model(model_path.string());
  const std::int64_t cycle_ms = map.integer("cycle_ms", 8, {4, 8});
  if (cycle_ms != 4 && cycle_ms != 8)
    map.fail("cycle_ms", "must be 8 or 4, got " + csv::short_number(double(cycle_ms)));
  o.cycle_s = static_cast<double>(cycle_ms) / 1000.0;
  o.version = static_cast<std::uint32_t>(map.integer("version", 1, {1, 3}));
  o.initial =
      map.vector("initial_deg", 6, Eigen::VectorXd::Zero(6), {-720, 720}) * common::kRadPerDeg;
  o.servo_tau_s = map.number("servo_tau_s", o.servo_tau_s, {0.0, 1.0});
  o.jump_factor = map.number("jump_factor", o.jump_factor, {1.0, 100.0});
  o.missed_cycles = static_cast<int>(map.integer("missed_cycles", o.missed_cycles, {1, 1000}));
  o.limit_scale = map.number("limit_scale", o.limit_scale, {0.01, 10.0});
  map.finish();
  if (!within_position_limits(o.model.limits, o.initial)) {
    map.fail("initial_deg", "the initial position is outside the robot's joint limits");
  }
  return o;
}

struct RobotSim::Impl {
  RobotSimOptions o;
  UdpSocket socket;
  std::atomic<bool> quit{false};
  std::atomic<bool> silent{false};
  std::thread thread;
  Clock::time_point epoch = Clock::now();

  mutable std::mutex mu;  // guards everything below that snapshots read
  SimState state = SimState::kIdle;
  std::vector<SimAlarm> alarms;
  JointVector actual, cmd;  // rad
  std::uint64_t accepted = 0, sessions = 0, statuses = 0;

  // Session (simulator thread only).
  UdpPeer peer;
  std::uint32_t session_version = 1;
  std::uint32_t seq = 0;       // last status sent
  std::uint32_t answered = 0;  // last status answered by a command
  bool commanding = false;
  bool got_command = false;  // since the last status (kStatusCmdReceived)
  int end_cycles = 0;        // cycles spent in finished/alarm without a stop
  JointVector q1, v1, a1;    // deg, last accepted command and its rates

  Kinematics kinematics;  // for the status's Cartesian flange pose

  explicit Impl(RobotSimOptions opt)
      : o(std::move(opt)), socket(o.host, o.port), kinematics(o.model) {
    actual = o.initial;
    cmd = o.initial;
  }

  void log(const std::string& line) {
    if (o.log) o.log(line);
  }

  void trip(const std::string& code, const std::string& message) {
    {
      std::lock_guard lock(mu);
      alarms.push_back({code, message, seq});
      state = SimState::kAlarm;
    }
    end_cycles = 0;
    log("ALARM " + code + " " + message + " (status sequence " + std::to_string(seq) + ")");
  }

  void run() {
    auto next = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(o.cycle_s));
    const auto cycle =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.cycle_s));
    std::array<std::uint8_t, 256> buf{};
    while (!quit.load()) {
      const auto now = Clock::now();
      if (now >= next) {
        tick();
        next += cycle;
        if (next < now) next = now + cycle;  // fell far behind (debugger, load): no burst
        continue;
      }
      UdpPeer from;
      const auto n = socket.receive(
          buf, std::chrono::duration_cast<std::chrono::microseconds>(next - now), &from);
      if (n && !silent.load()) {
        handle(std::span<const std::uint8_t>(buf.data(), std::min(*n, buf.size() + 1)), from,
               *n > buf.size());
      }
    }
  }

  void tick() {
    if (silent.load()) return;
    SimState s;
    {
      std::lock_guard lock(mu);
      s = state;
    }
    if (s == SimState::kIdle) return;
    if (s == SimState::kStreaming && commanding &&
        seq - answered > std::uint32_t(o.missed_cycles)) {
      trip("MOTN-603", "the command stream stopped while the controller waits: " +
                           std::to_string(seq - answered) + " statuses unanswered (allowed " +
                           std::to_string(o.missed_cycles) + ")");
      s = SimState::kAlarm;
    }
    if (s == SimState::kFinished || s == SimState::kAlarm) {
      // Without a stop the controller gives up after a second and goes idle.
      if (++end_cycles > static_cast<int>(1.0 / o.cycle_s)) {
        std::lock_guard lock(mu);
        state = SimState::kIdle;
        log("no stop after the stream ended: idle");
        return;
      }
    }
    StatusPacket st;
    {
      std::lock_guard lock(mu);
      const double alpha = o.servo_tau_s <= 0.0 ? 1.0 : 1.0 - std::exp(-o.cycle_s / o.servo_tau_s);
      actual += alpha * (cmd - actual);
      st.version = session_version;
      st.sequence = ++seq;
      if (s == SimState::kWaiting || s == SimState::kStreaming)
        st.status = kStatusReady | kStatusSysReady;
      else if (s == SimState::kFinished)
        st.status = kStatusSysReady;
      if (got_command) st.status |= kStatusCmdReceived;
      if ((cmd - actual).cwiseAbs().maxCoeff() > 1e-6) st.status |= kStatusInMotion;
      const WireJoints w = to_wire(actual);
      for (std::size_t i = 0; i < 9; ++i) st.joint[i] = w[i];
      // Flange in the robot base frame: x, y, z in mm, then FANUC's W, P, R
      // in degrees (R = Rz(R) Ry(P) Rx(W)).
      const Eigen::Isometry3d T = kinematics.forward(actual);
      const Eigen::Vector3d rpw = T.rotation().eulerAngles(2, 1, 0);
      for (int i = 0; i < 3; ++i) {
        st.cartesian[static_cast<std::size_t>(i)] = static_cast<float>(T.translation()[i] * 1000.0);
      }
      st.cartesian[3] = static_cast<float>(rpw[2] / common::kRadPerDeg);
      st.cartesian[4] = static_cast<float>(rpw[1] / common::kRadPerDeg);
      st.cartesian[5] = static_cast<float>(rpw[0] / common::kRadPerDeg);
      ++statuses;
    }
    got_command = false;
    st.timestamp_ms = static_cast<std::uint32_t>(
        std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - epoch).count());
    socket.send_to(peer, encode(st));
  }

  bool streaming_state() const {
    return state == SimState::kWaiting || state == SimState::kStreaming;
  }

  void handle(std::span<const std::uint8_t> bytes, const UdpPeer& from, bool oversize) {
    bool from_peer;
    bool active;
    {
      std::lock_guard lock(mu);
      from_peer = peer.valid() && from == peer;
      active = streaming_state();
    }
    ClientPacket packet;
    try {
      if (oversize) throw ProtocolError("packet larger than any Stream Motion packet");
      packet = decode_client_packet(bytes);
    } catch (const ProtocolError& e) {
      if (active && from_peer) {
        trip("MOTN-625", std::string("malformed packet: ") + e.what());
      } else {
        log("ignored malformed packet from " + from.to_string() + ": " + e.what());
      }
      return;
    }
    if (const auto* req = std::get_if<LimitRequest>(&packet)) {
      answer_limit(*req, from);
    } else if (const auto* start = std::get_if<StartPacket>(&packet)) {
      on_start(*start, from, active, from_peer);
    } else if (const auto* stop = std::get_if<StopPacket>(&packet)) {
      on_stop(*stop, from, from_peer);
    } else {
      on_command(std::get<CommandPacket>(packet), from, active, from_peer);
    }
  }

  void answer_limit(const LimitRequest& req, const UdpPeer& from) {
    LimitReply rep;
    rep.version = req.version;
    rep.axis = req.axis;
    rep.kind = req.kind;
    const int i = static_cast<int>(req.axis) - 1;
    if (i >= kRobotJoints) {
      log("limit request for unused axis " + std::to_string(req.axis) + " ignored");
      return;
    }
    const JointLimits& l = o.model.limits;
    const double v = req.kind == LimitKind::kVelocity       ? l.max_velocity[i]
                     : req.kind == LimitKind::kAcceleration ? l.max_acceleration[i]
                                                            : l.max_jerk[i];
    rep.value = static_cast<float>(v / common::kRadPerDeg * o.limit_scale);
    socket.send_to(from, encode(rep));
  }

  void on_start(const StartPacket& p, const UdpPeer& from, bool active, bool from_peer) {
    if (active) {
      log(from_peer
              ? "duplicate start ignored"
              : "start from " + from.to_string() + " ignored: streaming to " + peer.to_string());
      return;
    }
    if (p.version != o.version) {
      log("start from " + from.to_string() + " with protocol version " + std::to_string(p.version) +
          " refused: this controller speaks version " + std::to_string(o.version));
      return;
    }
    std::lock_guard lock(mu);
    peer = from;
    session_version = p.version;
    state = SimState::kWaiting;
    answered = seq;
    commanding = false;
    got_command = false;
    end_cycles = 0;
    cmd = actual;  // the robot is at rest where it is
    q1 = actual / common::kRadPerDeg;
    v1.setZero();
    a1.setZero();
    if (o.log)
      o.log("start from " + from.to_string() + " (version " + std::to_string(p.version) + ")");
  }

  void on_stop(const StopPacket&, const UdpPeer& from, bool from_peer) {
    if (!from_peer) {
      log("stop from " + from.to_string() + " ignored: not the streaming client");
      return;
    }
    std::lock_guard lock(mu);
    if (state == SimState::kFinished) ++sessions;
    // Alarms stay in alarms(); a stop ends the session whatever its state.
    state = SimState::kIdle;
    peer = UdpPeer{};
    if (o.log) o.log("stop from " + from.to_string());
  }

  void on_command(const CommandPacket& c, const UdpPeer& from, bool active, bool from_peer) {
    if (!active || !from_peer) {
      log("command " + std::to_string(c.sequence) + " from " + from.to_string() +
          " ignored: no stream open for it");
      return;
    }
    if (c.version != session_version) {
      trip("MOTN-625", "command version " + std::to_string(c.version) +
                           " differs from the session's " + std::to_string(session_version));
      return;
    }
    if (c.data_style != kDataStyleJoint) {
      trip("MOTN-625", "Cartesian command (data_style 0): this controller takes joint data only");
      return;
    }
    if (c.sequence > seq) {
      trip("MOTN-625", "command sequence " + std::to_string(c.sequence) +
                           " is ahead of the last status (" + std::to_string(seq) + ")");
      return;
    }
    if (c.sequence != answered + 1) {
      trip("MOTN-625", "command sequence " + std::to_string(c.sequence) +
                           " out of order: expected " + std::to_string(answered + 1));
      return;
    }
    WireJoints w{};
    for (std::size_t i = 0; i < 9; ++i) w[i] = c.target[i];
    const JointVector q_rad = from_wire(w);
    const JointLimits& l = o.model.limits;
    for (int i = 0; i < kRobotJoints; ++i) {
      if (q_rad[i] < l.lower[i] || q_rad[i] > l.upper[i]) {
        trip("MOTN-017", joint_name(i) + " commanded to " +
                             csv::short_number(q_rad[i] / common::kRadPerDeg) + " deg, outside [" +
                             csv::short_number(l.lower[i] / common::kRadPerDeg) + ", " +
                             csv::short_number(l.upper[i] / common::kRadPerDeg) + "]");
        return;
      }
    }
    const double dt = o.cycle_s;
    const JointVector q = q_rad / common::kRadPerDeg;
    const JointVector e = wire_rounding_deg(w);
    const JointVector v = (q - q1) / dt;
    const JointVector a = (v - v1) / dt;
    const JointVector j = (a - a1) / dt;
    for (int i = 0; i < kRobotJoints; ++i) {
      const std::string axis = joint_name(i);
      const double vmax = l.max_velocity[i] / common::kRadPerDeg * o.limit_scale;
      const double amax = l.max_acceleration[i] / common::kRadPerDeg * o.limit_scale;
      const double jmax = l.max_jerk[i] / common::kRadPerDeg * o.limit_scale;
      const double step = std::fabs(q[i] - q1[i]);
      if (step > o.jump_factor * vmax * dt + e[i]) {
        trip("MOTN-720",
             axis + " jumps " + csv::short_number(step) + " deg in one cycle (allowed " +
                 csv::short_number(o.jump_factor * vmax * dt) + " deg)" +
                 (commanding ? "" : " on the first command, away from the actual position"));
        return;
      }
      if (std::fabs(v[i]) > vmax + 2 * e[i] / dt) {
        trip("MOTN-721", axis + " velocity " + csv::short_number(v[i]) + " deg/s over the limit " +
                             csv::short_number(vmax));
        return;
      }
      if (std::fabs(a[i]) > amax + 4 * e[i] / (dt * dt)) {
        trip("MOTN-721", axis + " acceleration " + csv::short_number(a[i]) +
                             " deg/s^2 over the limit " + csv::short_number(amax));
        return;
      }
      if (std::fabs(j[i]) > jmax + 8 * e[i] / (dt * dt * dt)) {
        trip("MOTN-722", axis + " jerk " + csv::short_number(j[i]) + " deg/s^3 over the limit " +
                             csv::short_number(jmax));
        return;
      }
    }
    std::lock_guard lock(mu);
    q1 = q;
    v1 = v;
    a1 = a;
    cmd = q_rad;
    answered = c.sequence;
    commanding = true;
    got_command = true;
    ++accepted;
    state = c.last_data ? SimState::kFinished : SimState::kStreaming;
    end_cycles = 0;
  }
};

RobotSim::RobotSim(RobotSimOptions options) {
  if (options.cycle_s != 0.008 && options.cycle_s != 0.004) {
    throw std::invalid_argument("robot-sim: cycle " + csv::short_number(options.cycle_s * 1000) +
                                " ms is not one a controller offers (8 or 4 ms)");
  }
  if (options.version < kMinProtocolVersion || options.version > kMaxProtocolVersion) {
    throw std::invalid_argument("robot-sim: protocol version " + std::to_string(options.version) +
                                " is not supported (allowed 1..3)");
  }
  const JointLimits& l = options.model.limits;
  for (int i = 0; i < kRobotJoints; ++i) {
    if (!(l.max_velocity[i] > 0) || !(l.max_acceleration[i] > 0) || !(l.max_jerk[i] > 0) ||
        !(l.lower[i] < l.upper[i])) {
      throw std::invalid_argument("robot-sim: the robot model's limits for J" +
                                  std::to_string(i + 1) +
                                  " are missing or invalid (load a robot model file)");
    }
  }
  if (!within_position_limits(l, options.initial)) {
    throw std::invalid_argument("robot-sim: the initial position is outside the joint limits");
  }
  impl_ = std::make_unique<Impl>(std::move(options));
  impl_->thread = std::thread([this] { impl_->run(); });
}

RobotSim::~RobotSim() {
  impl_->quit.store(true);
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::uint16_t RobotSim::port() const { return impl_->socket.local_port(); }
std::string RobotSim::url() const {
  return "udp://" + impl_->o.host + ":" + std::to_string(port());
}
SimState RobotSim::state() const {
  std::lock_guard lock(impl_->mu);
  return impl_->state;
}
std::vector<SimAlarm> RobotSim::alarms() const {
  std::lock_guard lock(impl_->mu);
  return impl_->alarms;
}
JointVector RobotSim::actual() const {
  std::lock_guard lock(impl_->mu);
  return impl_->actual;
}
JointVector RobotSim::commanded() const {
  std::lock_guard lock(impl_->mu);
  return impl_->cmd;
}
std::uint64_t RobotSim::commands_accepted() const {
  std::lock_guard lock(impl_->mu);
  return impl_->accepted;
}
std::uint64_t RobotSim::sessions_completed() const {
  std::lock_guard lock(impl_->mu);
  return impl_->sessions;
}
std::uint64_t RobotSim::statuses_sent() const {
  std::lock_guard lock(impl_->mu);
  return impl_->statuses;
}
void RobotSim::set_silent(bool s) { impl_->silent.store(s); }

}  // namespace freefloat::bridge
