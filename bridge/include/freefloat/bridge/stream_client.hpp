// The safe Stream Motion client (testbed.md "What a safe client does" 1-5;
// docs/stream-motion.md "Client"). One client per robot; two can run in
// parallel threads (robots A and B).
//
//   StreamClient robot(resolve_udp_peer("udp://10.0.0.2:60015"), model, opts);
//   ProbeResult p = robot.probe();          // limits + live joints, then stop
//   JointTrajectory t = plan_from(p.live);  // e.g. bridge::plan_mission(...)
//   StreamReport r = robot.stream(t);       // never throws for robot behaviour
//   if (!r.ok) report(r.fault);             // watchdog, alarm, sequence anomaly, refused
//
// probe(): sends one limit request per axis and kind (velocity, acceleration,
// jerk; retried), then start, reads the live joints from the first status,
// and sends stop. Its limits are the model's with the controller's rates
// (with_controller_limits).
// stream(): start; waits for a status with the ready and system-ready bits;
// refuses to move unless that status's joints equal the trajectory's first
// sample (within start_tolerance_deg: never from an assumed position); then
// answers every status with exactly one command echoing its sequence: the
// next sample, each one checked by the safety layer (CommandGuard, margin
// applied) before it is sent; last_data = 1 on the last sample, then stop.
// It aborts (sends stop, reports a fault) on: a status sequence that is not
// the previous + 1, a status missing for longer than status_timeout
// (watchdog), the ready bits dropping (the controller raised an alarm), a
// sample the safety check refuses, or request_abort() (then it first slows
// down along the path to rest, every command still checked). Commands stop,
// so the controller holds the last commanded position.
// Every packet sent and received is logged to CSV (format in docs/stream-motion.md).
#pragma once

#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/stream_motion.hpp"
#include "freefloat/bridge/trajectory.hpp"
#include "freefloat/bridge/udp_socket.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

namespace freefloat::bridge {

struct StreamClientOptions {
  std::string name = "robot";         // in messages and the log ("robot A")
  std::uint32_t version = 1;          // protocol version (1..3)
  std::string bind_host = "0.0.0.0";  // local address; port ephemeral
  double cycle_s = 0.008;             // the controller cycle the trajectory was shaped for
  // Watchdog: streaming stops if no status arrives for this long.
  std::chrono::milliseconds status_timeout{100};
  // How long to wait for the first status / a limit reply.
  std::chrono::milliseconds connect_timeout{2000};
  int limit_request_attempts = 3;
  bool read_limits = true;            // false: use the model's limits as they are
  double safety_margin = 0.05;        // >= 0.05 (safety.hpp)
  double start_tolerance_deg = 0.05;  // live vs trajectory[0], per joint
  double abort_ramp_s = 0.5;          // slowing to rest on request_abort()
  std::string log_csv;                // "" = no log; otherwise written (replaced) per call
};

struct ProbeResult {
  JointVector live = JointVector::Zero();  // rad, our convention (from_wire of the first status)
  StatusPacket first_status;
  JointLimits limits;  // the model's, with the controller's rates
  bool limits_from_controller = false;
};

struct StreamReport {
  bool ok = false;
  std::string fault;  // empty when ok; a user-facing reason otherwise
  std::uint64_t commands_sent = 0;
  std::uint64_t statuses_received = 0;
  std::size_t samples_streamed = 0;  // trajectory samples sent (abort ramp excluded)
  bool aborted = false;              // request_abort() was honoured
  JointVector live_at_start = JointVector::Zero();
  JointVector last_command = JointVector::Zero();   // rad
  JointVector last_feedback = JointVector::Zero();  // rad, the last status's joints
  double duration_s = 0.0;
};

class StreamClient {
 public:
  // Throws std::invalid_argument for a bad option (named) or a model without limits.
  StreamClient(UdpPeer robot, RobotModel model, StreamClientOptions options);
  ~StreamClient();
  StreamClient(const StreamClient&) = delete;
  StreamClient& operator=(const StreamClient&) = delete;

  // Throws std::runtime_error (naming the robot and address) when the
  // controller does not answer or answers nonsense.
  ProbeResult probe();
  // Streams `trajectory` (our convention, rad, one sample per cycle). Returns
  // a report; throws only for a trajectory that is empty or was shaped for
  // another cycle (std::invalid_argument), or a socket error.
  StreamReport stream(const JointTrajectory& trajectory);

  // Thread-safe: asks a running stream() to slow to rest and stop. Sticky:
  // a later stream() on this client aborts at once (use a new client).
  void request_abort() { abort_.store(true); }
  // The limits used by the safety check (after probe(), the controller's).
  const JointLimits& limits() const { return limits_; }

 private:
  class Log;
  class Session;  // one stream() call: its state and steps (stream_client.cpp)
  UdpPeer robot_;
  RobotModel model_;
  StreamClientOptions options_;
  JointLimits limits_;
  UdpSocket socket_;
  std::unique_ptr<Log> log_;
  std::atomic<bool> abort_{false};
};

}  // namespace freefloat::bridge
