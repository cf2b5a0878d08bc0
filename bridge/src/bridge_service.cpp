#include "freefloat/bridge/bridge_service.hpp"

#include "csv_text.hpp"

#include "freefloat/client/client.hpp"
#include "freefloat/common/address.hpp"
#include "freefloat/metrics/metrics.hpp"
#include "freefloat/policy/snapshot.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <iomanip>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace freefloat::bridge {
namespace {

std::string fmt_number(double v) { return csv::short_number(v); }

using nlohmann::json;
using Clock = std::chrono::steady_clock;

const char* const kStates[] = {"idle", "planning", "streaming", "holding", "fault"};

TargetEstimate pose_from_json(const json& v) {
  if (!v.is_array() || v.size() != 6) {
    throw std::invalid_argument(
        "target_pose must be an array of six numbers [x, y, z, roll, pitch, yaw] (m, rad), got " +
        v.dump());
  }
  double x[6];
  for (std::size_t i = 0; i < 6; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
      throw std::invalid_argument("target_pose[" + std::to_string(i) +
                                  "] is not a finite number: " + v[i].dump());
    }
    x[i] = v[i].get<double>();
  }
  TargetEstimate t;
  t.position = Eigen::Vector3d(x[0], x[1], x[2]);
  t.rpy = Eigen::Vector3d(x[3], x[4], x[5]);
  return t;
}

json pose_to_json(const TargetEstimate& t) {
  return json::array(
      {t.position.x(), t.position.y(), t.position.z(), t.rpy.x(), t.rpy.y(), t.rpy.z()});
}

transport::SocketOptions socket_options(const BridgeServiceOptions& o) {
  transport::SocketOptions s;
  s.allow_remote = o.allow_remote;
  if (o.curve) s.curve_server = transport::CurveServerKeys{*o.curve};
  return s;
}

// The readings stream's socket: "udp://HOST:PORT", loopback unless allow_remote.
std::optional<UdpSocket> readings_socket(const BridgeServiceOptions& o) {
  if (o.readings_udp.empty()) return std::nullopt;
  constexpr std::string_view kScheme = "udp://";
  const std::string_view text = o.readings_udp;
  common::Address address;
  try {
    if (text.substr(0, kScheme.size()) != kScheme) throw std::invalid_argument("no udp://");
    std::string host_port(text.substr(kScheme.size()));
    // Port 0 (any free one) is "*" in the ZeroMQ form the parser reads.
    if (host_port.size() > 2 && host_port.ends_with(":0")) host_port.back() = '*';
    address = common::parse_address("tcp://" + host_port);
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument("bridge serve: --readings-udp '" + o.readings_udp +
                                "' is not udp://HOST:PORT (PORT 0: any free port)");
  }
  try {
    common::require_local_unless_allowed(address, o.allow_remote, "--allow-remote");
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("bridge serve: --readings-udp: ") + e.what() +
                                " (the readings stream has no CURVE: a remote sender is "
                                "trusted by the network)");
  }
  return std::optional<UdpSocket>(std::in_place, address.host == "*" ? "0.0.0.0" : address.host,
                                  address.port);
}

// Without an allow-list libzmq would admit every client that knows the
// server's public key; an allow-list without keys would be silently inert.
std::unique_ptr<transport::ZapHandler> make_zap(transport::Context& context,
                                                const BridgeServiceOptions& o) {
  if (o.curve.has_value() == o.curve_authorized.empty()) {
    throw std::invalid_argument(
        "bridge serve: CURVE needs both the server key (--curve-server-key FILE) and at least one "
        "admitted client key (--curve-authorized FILE|DIR)");
  }
  if (!o.curve) return nullptr;
  if (!transport::curve_available()) {
    throw std::runtime_error(
        "bridge serve: this libzmq has no CURVE support (built without libsodium); install a "
        "libzmq with CURVE or drop --curve-server-key");
  }
  return std::make_unique<transport::ZapHandler>(context, o.curve_authorized);
}

}  // namespace

bool may_clear_fault(const transport::RequestOrigin& origin,
                     const std::vector<std::string>& operator_keys) {
  if (origin.local()) return true;
  return !origin.user_id.empty() && std::find(operator_keys.begin(), operator_keys.end(),
                                              origin.user_id) != operator_keys.end();
}

std::string policy_file_in(const std::string& policy_dir, const std::string& requested) {
  namespace fs = std::filesystem;
  if (policy_dir.empty()) {
    throw std::invalid_argument(
        "load_policy is off: this bridge has no snapshot directory (start bridge serve with "
        "--policy-dir DIR, or --policy FILE to allow its directory)");
  }
  if (requested.empty()) throw std::invalid_argument("load_policy needs a non-empty \"path\"");
  std::error_code ec;
  const fs::path dir = fs::weakly_canonical(fs::absolute(policy_dir), ec);
  const fs::path raw(requested);
  const fs::path file = fs::weakly_canonical(raw.is_absolute() ? raw : dir / raw, ec);
  const auto [end, at] = std::mismatch(dir.begin(), dir.end(), file.begin(), file.end());
  if (ec || end != dir.end() || at == file.end()) {
    throw std::invalid_argument("load_policy refused: " + requested +
                                " is outside the bridge's snapshot directory " + dir.string() +
                                " (--policy-dir)");
  }
  return file.string();
}

struct BridgeService::Impl {
  BridgeServiceOptions o;
  TestbedConfig testbed;
  transport::Context context;
  std::unique_ptr<transport::ZapHandler> zap;  // before rep: it must serve ZAP before the bind
  transport::ReplyServer rep;
  std::optional<UdpSocket> readings_udp;
  std::vector<std::uint8_t> datagram = std::vector<std::uint8_t>(std::size_t{1} << 16);
  metrics::MetricsRegistry metrics;
  std::unique_ptr<metrics::MetricsHttpServer> http;
  std::string policy_dir;  // where load_policy may read ("" = nowhere)

  mutable std::mutex mu;  // everything below
  std::string state = "idle";
  std::shared_ptr<const policy::Policy> policy;
  envs::ObservationOptions policy_observation;  // the learning features it reads
  std::string policy_source;
  std::uint64_t policy_version = 0;
  std::optional<TargetEstimate> last_observation;
  std::uint64_t observations = 0;
  std::uint64_t mission_id = 0;
  std::string last_result = "null";  // JSON text
  std::string fault;
  std::deque<TimedReading> readings;  // robot B's F/T sensor, oldest first
  std::string last_readings_refusal;
  std::uint64_t readings_datagrams = 0;
  Clock::time_point readings_received{};
  std::unique_ptr<MissionRunner> runner;
  std::thread worker;
  Clock::time_point mission_start;

  explicit Impl(BridgeServiceOptions opt)
      : o(std::move(opt)),
        testbed(load_testbed_config(o.testbed_path)),
        zap(make_zap(context, o)),
        rep(context, o.listen, socket_options(o)),
        readings_udp(readings_socket(o)),
        policy_dir(!o.policy_dir.empty() ? o.policy_dir
                   : o.policy_path.empty()
                       ? std::string()
                       : std::filesystem::absolute(o.policy_path).parent_path().string()) {
    if (!o.policy_dir.empty() && !std::filesystem::is_directory(o.policy_dir)) {
      throw std::invalid_argument("bridge serve: --policy-dir " + o.policy_dir +
                                  " is not a directory");
    }
    if (o.learner_timeout.count() <= 0) {
      throw std::invalid_argument("bridge serve: the learner timeout must be > 0 ms, got " +
                                  std::to_string(o.learner_timeout.count()));
    }
    if (o.learner_curve && o.learner.empty()) {
      throw std::invalid_argument(
          "bridge serve: CURVE keys for a learner (--learner-curve-client-key, "
          "--learner-curve-server-key) were given without --learner ENDPOINT");
    }
    if (o.learner_curve && !transport::curve_available()) {
      throw std::runtime_error(
          "bridge serve: this libzmq has no CURVE support (built without libsodium); install a "
          "libzmq with CURVE or drop the --learner-curve-* keys");
    }
    for (const char* s : kStates) {
      metrics.gauge("freefloat_bridge_state", "1 for the bridge's current state, else 0.",
                    {{"state", s}});
    }
    for (const char* r : {"done", "fault", "aborted"}) {
      metrics.counter("freefloat_bridge_missions_total", "Missions ended, by result.",
                      {{"result", r}});
    }
    metrics.counter("freefloat_bridge_missions_refused_total",
                    "Mission requests refused (busy, fault, no target, no policy).");
    metrics.counter("freefloat_bridge_observations_total", "Target-pose observations received.");
    for (const char* r : {"accepted", "malformed", "out_of_order", "implausible", "no_payload"}) {
      metrics.counter("freefloat_bridge_readings_total",
                      "F/T reading batches received, by result (accepted or why refused).",
                      {{"result", r}});
    }
    for (const char* op : {"reset", "load_policy"}) {
      metrics.counter("freefloat_bridge_requests_refused_total",
                      "Requests refused for where they came from.", {{"op", op}});
    }
    metrics.gauge("freefloat_bridge_last_mission_success", "1 if the last mission completed.");
    metrics.gauge("freefloat_bridge_last_mission_duration_seconds",
                  "Wall time of the last mission (probe + plan + stream).");
    metrics.gauge("freefloat_bridge_policy_loaded", "1 once a policy snapshot is loaded.");
    set_state_locked("idle");
    if (o.metrics_port >= 0) {
      metrics::MetricsServerOptions m;
      m.host = o.metrics_host;
      m.port = static_cast<std::uint16_t>(o.metrics_port);
      m.allow_remote = o.allow_remote;  // one switch for both sockets, as the learner's
      http = std::make_unique<metrics::MetricsHttpServer>(metrics, m);
    }
    if (!o.policy_path.empty() && std::filesystem::exists(o.policy_path)) {
      load_policy_locked(o.policy_path);
    } else if (!o.learner.empty()) {
      pull_policy_locked();
    } else if (!o.policy_path.empty()) {
      throw std::invalid_argument("--policy " + o.policy_path +
                                  ": no such file (or give --learner to pull one)");
    }
  }

  ~Impl() {
    std::unique_lock lock(mu);
    if (runner) runner->request_abort();
    lock.unlock();
    if (worker.joinable()) worker.join();
  }

  void set_state_locked(const std::string& s) {
    state = s;
    for (const char* k : kStates) {
      metrics
          .gauge("freefloat_bridge_state", "1 for the bridge's current state, else 0.",
                 {{"state", k}})
          .set(s == k ? 1.0 : 0.0);
    }
  }

  void load_policy_locked(const std::string& path) {
    const policy::PolicySnapshot snapshot = policy::load_snapshot(path);
    auto p = std::make_shared<const policy::Policy>(snapshot);
    policy = std::move(p);
    policy_observation = envs::observation_options_of(snapshot.metadata.observation_names);
    policy_source = path;
    policy_version = snapshot.metadata.policy_version;
    metrics.gauge("freefloat_bridge_policy_loaded", "1 once a policy snapshot is loaded.").set(1);
  }

  void pull_policy_locked() {
    if (o.learner.empty()) {
      throw std::invalid_argument("no learner configured (start serve with --learner ENDPOINT)");
    }
    const std::string dest = o.policy_path.empty() ? "bridge-policy.pb" : o.policy_path;
    transport::SocketOptions socket;
    socket.curve_client = o.learner_curve;
    std::uint64_t v = 0;
    try {
      // The status probe tells "no snapshot yet" apart from silence; both
      // requests wait at most --learner-timeout-ms per attempt.
      const proto::StatusReply st = client::query_status(o.learner, o.learner_timeout, socket);
      if (st.latest_snapshot_version() == 0) {
        throw std::runtime_error(
            "it has written no snapshot yet (it writes one every evaluation.every_env_steps env "
            "steps; try pull_policy again later)");
      }
      v = client::pull_snapshot(o.learner, dest, {}, socket, o.learner_timeout);
    } catch (const std::exception& e) {
      throw std::runtime_error(
          "no policy from the learner at " + o.learner + ": " + e.what() +
          (o.learner_curve
               ? " [bridge serve: is this bridge's public key (of --learner-curve-client-key) on "
                 "the learner's --curve-authorized list, and --learner-curve-server-key the "
                 "learner's .public?]"
               : " [bridge serve: for a learner with CURVE give --learner-curve-client-key "
                 "(this bridge's .secret) and --learner-curve-server-key (the learner's "
                 ".public)]"));
    }
    load_policy_locked(dest);
    policy_source = dest + " (version " + std::to_string(v) + " from " + o.learner + ")";
  }

  bool busy_locked() const { return state == "planning" || state == "streaming"; }

  json reply(bool ok, json extra = json::object()) const {
    extra["ok"] = ok;
    extra["state"] = state;
    return extra;
  }
  json error(const std::string& message) const { return reply(false, {{"error", message}}); }

  json refuse_readings(const char* result, const std::string& why) {
    metrics
        .counter("freefloat_bridge_readings_total",
                 "F/T reading batches received, by result (accepted or why refused).",
                 {{"result", result}})
        .inc();
    last_readings_refusal = why;
    return error("readings refused (nothing kept): " + why);
  }

  // One batch of robot B's F/T readings from the socket's op, checked whole
  // before any is kept.
  json take_readings(const json& req) {
    if (!o.payload) return keep_readings({});
    if (!req.contains("rows") || !req["rows"].is_array() || req["rows"].empty()) {
      return refuse_readings("malformed",
                             "\"rows\" must be a non-empty array of [t_s, w_deg, p_deg, r_deg, "
                             "fx_n, fy_n, fz_n, tx_nm, ty_nm, tz_nm]");
    }
    std::vector<std::array<double, 10>> rows;
    for (std::size_t i = 0; i < req["rows"].size(); ++i) {
      const json& row = req["rows"][i];
      if (!row.is_array() || row.size() != 10) {
        return refuse_readings("malformed",
                               "row " + std::to_string(i) + " is not an array of ten numbers");
      }
      std::array<double, 10>& r = rows.emplace_back();
      for (std::size_t c = 0; c < 10; ++c) {
        if (!row[c].is_number() || !std::isfinite(row[c].get<double>())) {
          return refuse_readings("malformed", "row " + std::to_string(i) + ", column " +
                                                  std::to_string(c) + " is not a finite number");
        }
        r[c] = row[c].get<double>();
      }
    }
    return take_reading_rows(rows);
  }

  // One datagram of the readings stream (its source is named in the refusal).
  json take_readings_datagram(std::string_view text, const std::string& from) {
    if (!o.payload) return keep_readings({});
    std::vector<TimedReading> batch;
    try {
      batch = parse_readings_datagram(text, "datagram from " + from);
    } catch (const std::exception& e) {
      return refuse_readings("malformed", e.what());
    }
    return keep_readings(std::move(batch));
  }

  // As CSV through the file parser: one set of checks for files, the op and the stream.
  json take_reading_rows(const std::vector<std::array<double, 10>>& rows) {
    std::string csv = std::string(kStreamHeader) + "\n";
    for (const auto& row : rows) {
      for (std::size_t c = 0; c < row.size(); ++c) {
        std::ostringstream cell;
        cell << std::setprecision(17) << row[c];
        if (c > 0) csv += ',';
        csv += cell.str();
      }
      csv += '\n';
    }
    std::vector<TimedReading> batch;
    try {
      batch = parse_timed_ft_readings_csv(csv, "readings");
    } catch (const std::exception& e) {
      return refuse_readings("malformed", e.what());
    }
    return keep_readings(std::move(batch));
  }

  // A parsed batch: kept whole, or refused whole.
  json keep_readings(std::vector<TimedReading> batch) {
    if (!o.payload) {
      return refuse_readings("no_payload",
                             "this bridge has no payload (start bridge serve with --payload "
                             "P.json of `bridge payload-id --json`, --mass and --inertia)");
    }
    if (!readings.empty() && !(batch.front().t > readings.back().t)) {
      return refuse_readings("out_of_order", "the first row's time " + fmt_number(batch.front().t) +
                                                 " s does not follow the last reading's " +
                                                 fmt_number(readings.back().t) + " s");
    }
    for (std::size_t i = 0; i < batch.size(); ++i) {
      const double f = batch[i].reading.wrench.force.norm();
      const double m = batch[i].reading.wrench.moment.norm();
      if (f > o.readings_max_force_n || m > o.readings_max_moment_nm) {
        return refuse_readings(
            "implausible",
            "row " + std::to_string(i) + ": |F| " + fmt_number(f) + " N, |T| " + fmt_number(m) +
                " N·m (the most a reading may show: " + fmt_number(o.readings_max_force_n) +
                " N, " + fmt_number(o.readings_max_moment_nm) + " N·m)");
      }
    }
    readings.insert(readings.end(), batch.begin(), batch.end());
    while (readings.back().t - readings.front().t > o.readings_window_s) readings.pop_front();
    readings_received = Clock::now();
    metrics
        .counter("freefloat_bridge_readings_total",
                 "F/T reading batches received, by result (accepted or why refused).",
                 {{"result", "accepted"}})
        .inc();
    return reply(true, {{"accepted", batch.size()},
                        {"readings", readings.size()},
                        {"span_s", readings.back().t - readings.front().t}});
  }

  // The target's motion from the readings received so far; "" or why not.
  std::string motion_from_readings(std::vector<MotionSample>& motion) const {
    if (!o.payload) return "no payload configured (--payload, --mass, --inertia)";
    if (readings.empty()) return "no F/T readings received (op readings)";
    const double age = std::chrono::duration<double>(Clock::now() - readings_received).count();
    if (age > o.readings_max_age_s) {
      return "the F/T readings are stale: the newest came " + fmt_number(age) +
             " s ago (the limit is " + fmt_number(o.readings_max_age_s) + " s)";
    }
    try {
      motion = target_motion({readings.begin(), readings.end()}, *o.payload, o.target_body,
                             o.disturbance);
    } catch (const std::exception& e) {
      return std::string("the disturbance model refused the readings: ") + e.what();
    }
    return "";
  }

  json start_mission(const json& req) {
    auto refuse = [&](const std::string& why) {
      metrics
          .counter("freefloat_bridge_missions_refused_total",
                   "Mission requests refused (busy, fault, no target, no policy).")
          .inc();
      return error(why);
    };
    if (busy_locked()) {
      return refuse("refused: mission " + std::to_string(mission_id) + " is " + state +
                    "; one mission at a time (send abort to stop it)");
    }
    if (state == "fault") {
      return refuse("refused: the bridge is in fault (" + fault +
                    "); check the robots, then send reset");
    }
    if (!policy) return refuse("refused: no policy loaded (load_policy or pull_policy first)");
    TargetEstimate target;
    if (req.contains("target_pose")) {
      target = pose_from_json(req["target_pose"]);
    } else if (last_observation) {
      target = *last_observation;
    } else {
      return refuse("refused: no target pose (send observe first, or give target_pose)");
    }
    if (worker.joinable()) worker.join();  // the previous mission has ended (state not busy)
    MissionRunOptions run = o.run;
    run.mission.observation = policy_observation;
    const std::uint64_t id = mission_id + 1;
    if (!run.out_dir.empty()) {
      run.out_dir =
          (std::filesystem::path(run.out_dir) / ("mission-" + std::to_string(id))).string();
    }
    if (req.contains("target_motion")) {
      const json& m = req["target_motion"];
      if (!m.is_string() ||
          (m.get<std::string>() != "readings" && m.get<std::string>() != "tumble"))
        return refuse("target_motion must be \"readings\" or \"tumble\", got " + m.dump());
      if (m.get<std::string>() == "readings") {
        if (const std::string why = motion_from_readings(run.mission.tumble.motion); !why.empty())
          return refuse("refused: target_motion readings: " + why);
      } else {
        run.mission.tumble.motion.clear();
      }
    }
    if (req.contains("mode")) {
      const json& m = req["mode"];
      if (!m.is_number_integer() || (m.get<int>() != 1 && m.get<int>() != 2)) {
        return refuse("mode must be 1 or 2, got " + m.dump());
      }
      run.mission.mode =
          m.get<int>() == 1 ? EquivalenceMode::kInertial : EquivalenceMode::kBaseRelative;
    }
    run.phase = [this](const std::string& p) {
      std::lock_guard lock(mu);
      set_state_locked(p == "streaming" ? "streaming" : "planning");
    };
    try {
      runner = std::make_unique<MissionRunner>(testbed, run);
    } catch (const std::exception& e) {
      return refuse(std::string("refused: ") + e.what());
    }
    mission_id = id;
    set_state_locked("planning");
    mission_start = Clock::now();
    std::shared_ptr<const policy::Policy> pol = policy;
    MissionRunner* r = runner.get();
    worker = std::thread([this, pol, r, target] { run_mission(*pol, *r, target); });
    return reply(true, {{"mission", id}, {"target_pose", pose_to_json(target)}});
  }

  void run_mission(const policy::Policy& pol, MissionRunner& r, const TargetEstimate& target) {
    MissionResult result;
    try {
      result = r.run(pol, target);
    } catch (const std::exception& e) {
      result.ok = false;
      result.stage = "io";
      result.fault = e.what();
    }
    std::lock_guard lock(mu);
    last_result = result.to_json();
    const double seconds = std::chrono::duration<double>(Clock::now() - mission_start).count();
    metrics
        .gauge("freefloat_bridge_last_mission_duration_seconds",
               "Wall time of the last mission (probe + plan + stream).")
        .set(seconds);
    metrics.gauge("freefloat_bridge_last_mission_success", "1 if the last mission completed.")
        .set(result.ok ? 1 : 0);
    // An operator's abort leaves the robots at rest: holding. Anything else
    // that stopped a mission is a fault, kept until an explicit reset.
    const bool operator_abort = !result.ok && result.aborted && r_aborted_by_request;
    const char* outcome = result.ok ? "done" : operator_abort ? "aborted" : "fault";
    metrics
        .counter("freefloat_bridge_missions_total", "Missions ended, by result.",
                 {{"result", outcome}})
        .inc();
    if (result.ok) {
      set_state_locked("idle");
    } else if (operator_abort) {
      set_state_locked("holding");
    } else {
      fault = result.stage + ": " + result.fault;
      set_state_locked("fault");
    }
    r_aborted_by_request = false;
  }
  bool r_aborted_by_request = false;  // guarded by mu

  json handle(const json& req, const transport::RequestOrigin& origin) {
    std::lock_guard lock(mu);
    if (!req.is_object() || !req.contains("op") || !req["op"].is_string()) {
      return error(
          "a request is a JSON object with \"op\": observe, mission, status, abort, "
          "reset, load_policy, pull_policy or readings");
    }
    const std::string op = req["op"].get<std::string>();
    if (op == "observe") {
      if (!req.contains("target_pose")) return error("observe needs target_pose [x,y,z,r,p,y]");
      last_observation = pose_from_json(req["target_pose"]);
      ++observations;
      metrics.counter("freefloat_bridge_observations_total", "Target-pose observations received.")
          .inc();
      return reply(true, {{"observations", observations}});
    }
    if (op == "mission") return start_mission(req);
    if (op == "readings") return take_readings(req);
    if (op == "status") {
      json s = {{"mission", mission_id},
                {"observations", observations},
                {"policy", policy ? json(policy_source) : json(nullptr)},
                {"policy_version", policy ? json(policy_version) : json(nullptr)},
                {"last_result", json::parse(last_result)}};
      if (last_observation) s["last_observation"] = pose_to_json(*last_observation);
      if (o.payload) {
        s["readings"] = {
            {"kept", readings.size()},
            {"span_s", readings.empty() ? 0.0 : readings.back().t - readings.front().t},
            {"datagrams", readings_datagrams},
            {"last_refusal", last_readings_refusal}};
      }
      if (state == "fault") s["fault"] = fault;
      return reply(true, s);
    }
    if (op == "abort") {
      if (!busy_locked() || !runner) return error("nothing to abort: no mission is running");
      r_aborted_by_request = true;
      runner->request_abort();
      return reply(true, {{"mission", mission_id}});
    }
    if (op == "reset") {
      if (busy_locked()) return error("reset refused while a mission runs (send abort)");
      if (state == "fault" && !may_clear_fault(origin, o.operator_keys)) {
        metrics
            .counter("freefloat_bridge_requests_refused_total",
                     "Requests refused for where they came from.", {{"op", "reset"}})
            .inc();
        return error(
            "reset refused: a fault (" + fault +
            ") is cleared from the bridge's own machine or by an operator's CURVE key "
            "(bridge serve --operator-key); this request came from " +
            (origin.peer_address.empty() ? std::string("an unknown peer") : origin.peer_address));
      }
      if (state == "fault" || state == "holding") {
        fault.clear();
        set_state_locked("idle");
      }
      return reply(true);
    }
    if (op == "load_policy" || op == "pull_policy") {
      if (busy_locked()) return error(op + " refused while a mission runs");
      if (op == "load_policy") {
        if (!req.contains("path") || !req["path"].is_string()) {
          return error("load_policy needs \"path\": a snapshot file");
        }
        std::string file;
        try {
          file = policy_file_in(policy_dir, req["path"].get<std::string>());
        } catch (const std::invalid_argument& e) {
          metrics
              .counter("freefloat_bridge_requests_refused_total",
                       "Requests refused for where they came from.", {{"op", "load_policy"}})
              .inc();
          throw;
        }
        load_policy_locked(file);
      } else {
        pull_policy_locked();
      }
      return reply(true, {{"policy", policy_source}});
    }
    return error("unknown op '" + op +
                 "' (allowed: observe, mission, status, abort, reset, load_policy, pull_policy, "
                 "readings)");
  }

  // Every datagram waiting on the readings socket, each one batch.
  std::size_t take_datagrams() {
    if (!readings_udp) return 0;
    std::size_t taken = 0;
    UdpPeer from;
    while (const auto n = readings_udp->receive(datagram, std::chrono::microseconds(0), &from)) {
      ++taken;
      std::lock_guard lock(mu);
      ++readings_datagrams;
      if (*n > datagram.size()) {
        refuse_readings("malformed", "datagram from " + from.to_string() + " is larger than " +
                                         std::to_string(datagram.size()) + " bytes");
        continue;
      }
      take_readings_datagram(std::string_view(reinterpret_cast<const char*>(datagram.data()), *n),
                             from.to_string());
    }
    return taken;
  }

  std::string handle_text(const std::string& text, const transport::RequestOrigin& origin) {
    json req;
    try {
      req = json::parse(text);
    } catch (const std::exception& e) {
      std::lock_guard lock(mu);
      return error(std::string("the request is not valid JSON: ") + e.what()).dump();
    }
    try {
      return handle(req, origin).dump();
    } catch (const std::exception& e) {
      std::lock_guard lock(mu);
      return error(e.what()).dump();
    }
  }
};

BridgeService::BridgeService(BridgeServiceOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {}

BridgeService::~BridgeService() = default;

std::string BridgeService::endpoint() const { return impl_->rep.endpoint(); }
std::uint16_t BridgeService::readings_port() const {
  return impl_->readings_udp ? impl_->readings_udp->local_port() : std::uint16_t{0};
}
std::size_t BridgeService::take_readings_datagrams() { return impl_->take_datagrams(); }
std::uint16_t BridgeService::metrics_port() const {
  return impl_->http ? impl_->http->port() : std::uint16_t{0};
}
std::string BridgeService::state() const {
  std::lock_guard lock(impl_->mu);
  return impl_->state;
}

std::string BridgeService::handle(const std::string& request_json) {
  return impl_->handle_text(request_json, transport::RequestOrigin{});
}

std::string BridgeService::handle(const std::string& request_json,
                                  const transport::RequestOrigin& origin) {
  return impl_->handle_text(request_json, origin);
}

void BridgeService::serve(const std::atomic<bool>& stop) {
  const transport::ReplyServer::OriginHandler handler =
      [this](std::string_view req, const transport::RequestOrigin& origin, std::string& out) {
        out = impl_->handle_text(std::string(req), origin);
      };
  // With a readings stream the request poll is short so datagrams wait at
  // most ~10 ms (a 250 Hz sensor: a few readings) before they are kept.
  const auto poll = std::chrono::milliseconds(impl_->readings_udp ? 10 : 50);
  while (!stop.load()) {
    impl_->take_datagrams();
    impl_->rep.serve_once(handler, poll);
  }
  std::unique_lock lock(impl_->mu);
  if (impl_->runner && impl_->busy_locked()) {
    impl_->r_aborted_by_request = true;
    impl_->runner->request_abort();
  }
  lock.unlock();
  if (impl_->worker.joinable()) impl_->worker.join();
}

}  // namespace freefloat::bridge
