// `freefloat bridge serve`: the testbed's long-running service
// (docs/stream-motion.md "Service"). A ZeroMQ REP socket takes JSON
// requests, one JSON reply each:
//   {"op":"observe","target_pose":[x,y,z,roll,pitch,yaw]}  camera estimate (m, rad)
//   {"op":"mission"}  or with "target_pose":[...]          start a mission (latest estimate)
//   {"op":"status"}                                          state, policy, last result
//                                  ("policy": its source, "policy_version": its version)
//   {"op":"abort"}                                           slow to rest, then holding
//   {"op":"reset"}                                           fault -> idle (operator's act)
//   {"op":"load_policy","path":"policy.pb"} / {"op":"pull_policy"}   (idle/holding only)
//   {"op":"readings","rows":[[t_s,w_deg,p_deg,r_deg,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm],...]}
//                                  robot B's F/T sensor, live (needs `payload`)
//   {"op":"mission","target_motion":"readings"}   the target moves as the
//                                  readings received so far push it (disturbance.hpp)
// The readings may also come as a UDP stream (`readings_udp`): each datagram
// is one batch, one reading per line as ten comma-separated numbers in the
// order of the rows above, checked and counted as the op's rows are.
// Two requests are guarded beyond the socket's own CURVE: load_policy reads
// only snapshots inside `policy_dir` (so a client cannot make the bridge
// read any file it can name), and a reset that clears a fault is taken only
// from this machine (a loopback peer) or from a CURVE client whose key is one
// of `operator_keys` (a fault means someone should look at the robots).
// Every reply has "ok" (and "error" when false) and "state".
// States: idle -> planning -> streaming -> idle (mission done) | holding
// (aborted: robots at rest where they stopped) | fault (alarm, watchdog,
// IK failure, refusal: stopped safely, kept until "reset"; never retried).
// A mission request is refused unless the state is idle or holding.
// Metrics (Prometheus, metrics/metrics.hpp) on metrics_port: the state,
// missions by result, observations, last mission's success and duration.
// CURVE (transport/curve.hpp), as the learner's: with `curve` set the socket
// is a CURVE server and a ZAP handler admits only the `curve_authorized`
// client keys; any other client's request is dropped by libzmq before it
// reaches the service (the client gets no reply). The socket binds loopback
// only unless allow_remote. Pulling from a CURVE learner (`learner_curve`) is
// the other direction: the bridge is then the learner's client.
//
//   BridgeServiceOptions o;  o.listen = "tcp://127.0.0.1:5590";  o.policy_path = "p.pb";
//   BridgeService svc(o);                  // binds, loads the policy
//   std::atomic<bool> stop{false};
//   svc.serve(stop);                       // until stop (SIGINT/SIGTERM in the CLI)
#pragma once

#include "freefloat/bridge/disturbance.hpp"
#include "freefloat/bridge/mission_runner.hpp"
#include "freefloat/bridge/udp_socket.hpp"
#include "freefloat/transport/curve.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace freefloat::bridge {

struct BridgeServiceOptions {
  std::string listen = "tcp://127.0.0.1:5590";  // REP bind address (port "*": any free)
  // Permit a non-loopback listen and metrics address (camera pipeline,
  // Prometheus on another host).
  bool allow_remote = false;
  // CURVE server keys (`--curve-server-key FILE`) and the admitted clients'
  // public keys (`--curve-authorized`); both or neither (else invalid_argument).
  std::optional<transport::KeyPair> curve;
  std::vector<std::string> curve_authorized;
  std::string policy_path;  // snapshot file (pull_policy writes the pulled one here too)
  // The directory load_policy may read from (a relative "path" is taken
  // inside it); "" = policy_path's directory, and with neither load_policy
  // is refused.
  std::string policy_dir;
  // Z85 public keys of the CURVE clients that may clear a fault remotely
  // (`--operator-key FILE|DIR`, read as --curve-authorized is).
  std::vector<std::string> operator_keys;
  // Live F/T readings (op "readings"): the payload on robot B's sensor
  // (`bridge payload-id`) and the target it carries; without a payload the
  // op is refused. A batch is refused whole, counted by reason, when a row
  // is not ten finite numbers, its time does not follow the last reading's,
  // or its raw force or moment is above the plausible maximum; a mission
  // with "target_motion":"readings" is refused when the newest batch came
  // more than readings_max_age_s ago. Readings older than readings_window_s
  // (by their own clock) before the newest are let go.
  std::optional<Payload> payload;
  TargetBody target_body;
  DisturbanceOptions disturbance;
  double readings_max_age_s = 1.0;
  double readings_max_force_n = 1000.0;
  double readings_max_moment_nm = 200.0;
  double readings_window_s = 60.0;
  // "udp://HOST:PORT" to take readings datagrams on (port 0: any free one,
  // readings_port()); "" = none. Loopback only unless allow_remote: the
  // stream has no CURVE (a remote sender is trusted by the network).
  std::string readings_udp;
  std::string learner;  // learner request endpoint for pull_policy ("" = none)
  // A CURVE learner (`--learner-curve-client-key` / `--learner-curve-server-key`):
  // this bridge's client key pair and the learner's public key, as an actor
  // or `freefloat pull` uses them (transport/curve.hpp). Unset: plain TCP.
  std::optional<transport::CurveClientKeys> learner_curve;
  // Each pull first asks the learner's status (3 attempts of this long), so
  // an unreachable learner, or one that does not admit this key, is
  // reported within ~3x this, never waited on forever.
  std::chrono::milliseconds learner_timeout{1000};
  std::string testbed_path;  // configs/testbed/testbed.yaml
  MissionRunOptions run;     // robots, dry run, mission and client options
  std::string metrics_host = "127.0.0.1";
  int metrics_port = -1;  // -1: no metrics server; 0: any free port
  // Each mission writes its files to out_dir/mission-N when run.out_dir is set.
};

// Whether `origin` may clear a fault: a request from this machine, or from a
// CURVE client whose public key is one of `operator_keys`.
bool may_clear_fault(const transport::RequestOrigin& origin,
                     const std::vector<std::string>& operator_keys);

// The snapshot file a load_policy "path" names, inside `policy_dir` (a
// relative path is taken inside it; "..", symbolic links and absolute paths
// may not lead out of it). Throws std::invalid_argument naming the path and
// the directory otherwise, or when policy_dir is "".
std::string policy_file_in(const std::string& policy_dir, const std::string& requested);

class BridgeService {
 public:
  // Binds the socket, loads the testbed config and the policy (policy_path,
  // or pulls it from `learner` if that file does not exist). Throws with a
  // clear message for a bad address, file or snapshot, and (runtime_error)
  // for a learner that does not answer this bridge or has no snapshot yet.
  explicit BridgeService(BridgeServiceOptions options);
  ~BridgeService();  // aborts a running mission and waits for it
  BridgeService(const BridgeService&) = delete;
  BridgeService& operator=(const BridgeService&) = delete;

  std::string endpoint() const;         // the bound address, e.g. tcp://127.0.0.1:40123
  std::uint16_t metrics_port() const;   // 0 if no metrics server
  std::uint16_t readings_port() const;  // the readings_udp port, 0 if none
  std::string state() const;            // "idle", "planning", "streaming", "holding", "fault"

  // Answers requests (and takes readings datagrams) until `stop` is set
  // (polled every 50 ms, 10 ms with readings_udp); on stop, a running
  // mission is aborted (slowed to rest) and awaited.
  void serve(const std::atomic<bool>& stop);
  // Takes the readings datagrams waiting on readings_udp, without blocking
  // (serve does this; for tests and tools). Returns how many it read.
  std::size_t take_readings_datagrams();
  // One request -> one reply, as the socket does (for tests and tools); a
  // request without an origin counts as from this machine.
  std::string handle(const std::string& request_json);
  std::string handle(const std::string& request_json, const transport::RequestOrigin& origin);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace freefloat::bridge
