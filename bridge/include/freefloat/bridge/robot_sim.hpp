// A simulated FANUC controller speaking Stream Motion on UDP (docs/stream-motion.md
// "Simulator"), for tests and dry runs of the bridge without hardware.
//
//   RobotSimOptions o;  o.port = 0;  o.cycle_s = 0.008;   // limits: o.model.limits
//   RobotSim sim(o);                                      // serves on its own thread
//   std::string url = sim.url();                          // "udp://127.0.0.1:PORT"
//   ... run a client ...
//   for (const SimAlarm& a : sim.alarms()) std::cout << a.code << " " << a.message;
//
// Behaviour, per controller cycle once a client sent `start`: one status
// (sequence +1, joints = the servo's actual position, status bits). Each
// command must echo the oldest unanswered status's sequence; the commanded
// positions are checked like a controller does, then followed by a
// first-order servo. Alarms (any alarm ends streaming: bits drop to 0 and no
// further command is taken until a new `start`):
//   MOTN-720  jump: an axis moves more than jump_factor x max velocity x cycle
//             in one cycle, or the first command is away from the actual position
//   MOTN-721  velocity or acceleration over the limit (finite differences)
//   MOTN-722  jerk over the limit
//   MOTN-603  the command stream stopped while the controller waits: more
//             than missed_cycles statuses unanswered after the first command
//   MOTN-625  malformed, mis-ordered (sequence not the expected one, ahead
//             of the status), wrong protocol version, or Cartesian data style
//   MOTN-017  a commanded position outside the joint limits (an addition:
//             testbed.md lists no code for it; FANUC's is MOTN-017 "limit error")
// Rates are checked in the URDF convention (J3 absolute, as the bridge's
// safety layer checks them), with an allowance for the float32 rounding of
// the wire values. Limit requests are answered at any time with the model's
// limits (deg/s, deg/s^2, deg/s^3).
#pragma once

#include "freefloat/bridge/robot_model.hpp"
#include "freefloat/bridge/stream_motion.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace freefloat::common {
class ConfigMap;
}

namespace freefloat::bridge {

struct RobotSimOptions {
  std::string host = "127.0.0.1";  // address to bind
  std::uint16_t port = 0;          // 0: ephemeral (see RobotSim::port()); the robot's is 60015
  double cycle_s = 0.008;          // 0.008 or 0.004
  std::uint32_t version = 1;       // protocol version it speaks (1..3); others -> MOTN-625
  RobotModel model;                // limits (and names) of the simulated arm
  JointVector initial = JointVector::Zero();  // rad, URDF convention: position at power-on
  double servo_tau_s = 0.01;  // first-order lag of the actual position (0: follows exactly)
  double jump_factor = 1.5;   // MOTN-720 threshold, in units of max velocity x cycle
  int missed_cycles = 3;      // MOTN-603 after more unanswered statuses than this
  // Rate limits are multiplied by this (1: exactly the model's); <1 makes a
  // stricter controller than the client believes, for tests.
  double limit_scale = 1.0;
  // Called (from the simulator's thread) with one line per event: start,
  // stop, alarm, ignored packet. Must not block.
  std::function<void(const std::string&)> log;
};

// Reads a simulator config (docs/stream-motion.md): robot_model (path,
// relative to the file), cycle_ms (8 or 4), version, initial_deg[6],
// servo_tau_s, jump_factor, missed_cycles, limit_scale. Unknown keys and
// out-of-range values throw common::ConfigError naming file and key.
RobotSimOptions load_robot_sim_options(const std::string& path);

struct SimAlarm {
  std::string code;            // "MOTN-721"
  std::string message;         // what tripped it: axis, value, limit, sequence
  std::uint32_t sequence = 0;  // status sequence when it was raised
};

enum class SimState { kIdle, kWaiting, kStreaming, kFinished, kAlarm };
const char* to_string(SimState s);

class RobotSim {
 public:
  // Binds the socket and starts the thread; throws std::invalid_argument for
  // a bad option (named), std::runtime_error if the port cannot be bound.
  explicit RobotSim(RobotSimOptions options);
  ~RobotSim();  // stops the thread
  RobotSim(const RobotSim&) = delete;
  RobotSim& operator=(const RobotSim&) = delete;

  std::uint16_t port() const;
  std::string url() const;  // udp://HOST:PORT

  // Thread-safe snapshots of the simulator's state.
  SimState state() const;
  std::vector<SimAlarm> alarms() const;      // every alarm since construction
  JointVector actual() const;                // rad, URDF convention
  JointVector commanded() const;             // last accepted command, rad
  std::uint64_t commands_accepted() const;   // over all sessions
  std::uint64_t sessions_completed() const;  // streams ended by last_data (then stop)
  std::uint64_t statuses_sent() const;

  // Makes the simulator stop answering (no status at all) until resumed: a
  // controller that dies or a cable pulled, to test a client's watchdog.
  void set_silent(bool silent);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freefloat::bridge
