#include "freefloat/bridge/mission_runner.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/units.hpp"

#include <nlohmann/json.hpp>

#include <cmath>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace freefloat::bridge {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string joints_csv(const JointTrajectory& t) {
  std::string out = "sample,t_s,j1_deg,j2_deg,j3_deg,j4_deg,j5_deg,j6_deg\n";
  char line[256];
  for (std::size_t k = 0; k < t.size(); ++k) {
    const JointVector q = t.position[k] / common::kRadPerDeg;
    std::snprintf(line, sizeof line, "%zu,%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", k,
                  t.cycle_s * static_cast<double>(k), q[0], q[1], q[2], q[3], q[4], q[5]);
    out += line;
  }
  return out;
}

void pose_cells(std::string& out, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  char cell[192];
  std::snprintf(cell, sizeof cell, ",%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", T.translation().x(),
                T.translation().y(), T.translation().z(), q.w(), q.x(), q.y(), q.z());
  out += cell;
}

std::string simulation_csv(const SimulatedMission& s) {
  std::string out = "step,t_s";
  for (const char* f : {"ee", "target", "base"}) {
    for (const char* c : {"x", "y", "z", "qw", "qx", "qy", "qz"}) {
      out.append(",").append(f).append("_").append(c);
    }
  }
  out += "\n";
  for (std::size_t k = 0; k < s.ee.size(); ++k) {
    out += std::to_string(k);
    char t[32];
    std::snprintf(t, sizeof t, ",%.6f", s.dt_s * static_cast<double>(k));
    out += t;
    pose_cells(out, s.ee[k]);
    pose_cells(out, k < s.target.size() ? s.target[k] : Eigen::Isometry3d::Identity());
    pose_cells(out, k < s.base.size() ? s.base[k] : Eigen::Isometry3d::Identity());
    out += "\n";
  }
  return out;
}

nlohmann::json report_json(const StreamReport& r) {
  return {{"ok", r.ok},
          {"fault", r.fault},
          {"aborted", r.aborted},
          {"commands_sent", r.commands_sent},
          {"statuses_received", r.statuses_received},
          {"samples_streamed", r.samples_streamed},
          {"duration_s", r.duration_s}};
}

}  // namespace

std::string MissionResult::to_json() const {
  nlohmann::json j = {
      {"ok", ok},
      {"stage", stage},
      {"fault", fault},
      {"aborted", aborted},
      {"dry_run", dry_run},
      {"sim_success", sim_success},
      {"sim_final_distance_m", sim_final_distance_m},
      {"sim_final_theta_deg", sim_final_theta_deg},
      {"sim_min_distance_m", sim_min_distance_m},
      {"sim_steps", sim_steps},
      {"target_motion", target_motion},
      {"target_motion_samples", target_motion_samples},
      {"target_motion_duration_s", target_motion_duration_s},
      {"samples_a", samples_a},
      {"samples_b", samples_b},
      {"time_scale_a", time_scale_a},
      {"time_scale_b", time_scale_b},
      {"min_separation_m",
       std::isfinite(min_separation_m) ? nlohmann::json(min_separation_m) : nlohmann::json()},
      {"plan_seconds", plan_seconds},
      {"stream_seconds", stream_seconds}};
  if (!dry_run && stage != "probe" && stage != "plan") {
    j["robot_a"] = report_json(stream_a);
    j["robot_b"] = report_json(stream_b);
  }
  return j.dump();
}

MissionRunner::MissionRunner(TestbedConfig testbed, MissionRunOptions options)
    : testbed_(std::move(testbed)), options_(std::move(options)) {
  if (!options_.dry_run && (options_.robot_a.empty() || options_.robot_b.empty())) {
    throw std::invalid_argument(
        "both robot addresses are needed (--robot-a udp://HOST:PORT --robot-b udp://HOST:PORT), "
        "or --dry-run to plan without sending");
  }
  if (!options_.dry_run) {
    (void)resolve_udp_peer(options_.robot_a);  // bad addresses fail here, before any planning
    (void)resolve_udp_peer(options_.robot_b);
  }
  model_ = load_robot_model(robot_model_path(testbed_));
  // The testbed file's margin is a floor: a caller may ask for more, not less.
  options_.mission.safety_margin = std::max(options_.mission.safety_margin, testbed_.safety_margin);
  options_.client.safety_margin = std::max(options_.client.safety_margin, testbed_.safety_margin);
}

void MissionRunner::request_abort() {
  abort_.store(true);
  std::lock_guard lock(clients_mutex_);
  if (client_a_ != nullptr) client_a_->request_abort();
  if (client_b_ != nullptr) client_b_->request_abort();
}

namespace {

void record_simulation(MissionResult& res, const SimulatedMission& sim) {
  res.sim_success = sim.success;
  res.sim_final_distance_m = sim.final_d;
  res.sim_final_theta_deg = sim.final_theta * 180.0 / std::numbers::pi;
  res.sim_min_distance_m = sim.min_d;
  res.sim_steps = sim.ee.empty() ? 0 : sim.ee.size() - 1;
}

std::string plan_summary(const MissionResult& res) {
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << "planned in " << res.plan_seconds << " s: " << res.sim_steps
    << " simulated steps (success " << (res.sim_success ? "yes" : "no") << ", final distance "
    << res.sim_final_distance_m << " m, final orientation error " << res.sim_final_theta_deg
    << " deg); robot A " << res.samples_a << " samples (time scale " << res.time_scale_a
    << "), robot B " << res.samples_b << " samples (time scale " << res.time_scale_b << ")";
  return s.str();
}

std::string what(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const std::exception& x) {
    return x.what();
  } catch (...) {
    return "unknown error";
  }
}

// The first robot to fail is the cause; the other one's fault is "aborted on request".
std::string cause_of_stop(const MissionResult& res, bool abort_requested) {
  const bool a_caused = !res.stream_a.ok && !res.stream_a.aborted;
  const bool b_caused = !res.stream_b.ok && !res.stream_b.aborted;
  std::string f;
  if (a_caused) f = res.stream_a.fault;
  if (b_caused) f += (f.empty() ? "" : "; ") + res.stream_b.fault;
  if (f.empty())
    f = abort_requested ? "aborted on request" : res.stream_a.fault + res.stream_b.fault;
  return f;
}

}  // namespace

struct MissionRunner::Robots {
  RobotModel model_a, model_b;
  JointVector live_a, live_b;
  std::unique_ptr<StreamClient> a, b;
};

void MissionRunner::say(const std::string& line) const {
  if (options_.progress) options_.progress(line);
}

MissionResult MissionRunner::finish(MissionResult& res) const {
  if (!options_.out_dir.empty()) {
    common::write_file_atomically(
        (std::filesystem::path(options_.out_dir) / "mission.json").string(), res.to_json() + "\n");
  }
  return res;
}

// Connects to both controllers and reads their limits and live joints.
bool MissionRunner::probe(MissionResult& res, Robots& robots) {
  if (options_.phase) options_.phase("probing");
  res.stage = "probe";
  const std::filesystem::path out(options_.out_dir);
  try {
    StreamClientOptions oa = options_.client, ob = options_.client;
    oa.name = "robot A";
    ob.name = "robot B";
    oa.cycle_s = ob.cycle_s = options_.mission.shaping.cycle_s;
    if (!options_.out_dir.empty()) {
      oa.log_csv = (out / "robot_a_packets.csv").string();
      ob.log_csv = (out / "robot_b_packets.csv").string();
    }
    robots.a = std::make_unique<StreamClient>(resolve_udp_peer(options_.robot_a), model_, oa);
    robots.b = std::make_unique<StreamClient>(resolve_udp_peer(options_.robot_b), model_, ob);
    say("probing robot A at " + options_.robot_a + " and robot B at " + options_.robot_b);
    const ProbeResult pa = robots.a->probe();
    const ProbeResult pb = robots.b->probe();
    robots.live_a = pa.live;
    robots.live_b = pb.live;
    // Plan for the controllers' own rate limits, not the file's.
    robots.model_a.limits = pa.limits;
    robots.model_b.limits = pb.limits;
  } catch (const std::exception& e) {
    res.fault = e.what();
    return false;
  }
  return true;
}

// Simulates the policy's episode and solves both robots' joint paths.
bool MissionRunner::plan(MissionResult& res, const policy::Policy& policy,
                         const TargetEstimate& target, const Robots& robots, MissionPlan& plan) {
  if (options_.phase) options_.phase("planning");
  res.stage = "plan";
  say("planning: simulating the policy and solving IK for robots A and B");
  const std::filesystem::path out(options_.out_dir);
  const auto t_plan = Clock::now();
  try {
    SimulatedMission sim = simulate_mission(policy, target, testbed_, options_.mission);
    record_simulation(res, sim);
    // Written before IK: when planning refuses, the path it refused is on record.
    if (!options_.out_dir.empty()) {
      common::write_file_atomically((out / "simulation.csv").string(), simulation_csv(sim));
    }
    const Kinematics kin_a(robots.model_a), kin_b(robots.model_b);
    plan = plan_mission(std::move(sim), testbed_, kin_a, kin_b, robots.live_a, robots.live_b,
                        options_.mission);
  } catch (const std::exception& e) {
    res.plan_seconds = seconds_since(t_plan);
    res.fault = e.what();
    return false;
  }
  res.plan_seconds = seconds_since(t_plan);
  record_simulation(res, plan.simulation);
  res.samples_a = plan.robot_a.trajectory.size();
  res.samples_b = plan.robot_b.trajectory.size();
  res.time_scale_a = plan.robot_a.time_scale;
  res.time_scale_b = plan.robot_b.time_scale;
  res.min_separation_m = plan.workspace.min_separation_m;
  if (!options_.out_dir.empty()) {
    common::write_file_atomically((out / "robot_a_joints.csv").string(),
                                  joints_csv(plan.robot_a.trajectory));
    common::write_file_atomically((out / "robot_b_joints.csv").string(),
                                  joints_csv(plan.robot_b.trajectory));
  }
  say(plan_summary(res));
  return true;
}

// Streams both robots at once (B on its own thread); either one's failure
// slows the other to rest.
void MissionRunner::stream(MissionResult& res, const MissionPlan& plan, Robots& robots) {
  if (options_.phase) options_.phase("streaming");
  res.stage = "stream";
  say("streaming robot A (" + std::to_string(res.samples_a) + " samples) and robot B (" +
      std::to_string(res.samples_b) + " samples) at " +
      std::to_string(static_cast<int>(options_.mission.shaping.cycle_s * 1000 + 0.5)) + " ms");
  StreamClient& ca = *robots.a;
  StreamClient& cb = *robots.b;
  {
    std::lock_guard lock(clients_mutex_);
    client_a_ = &ca;
    client_b_ = &cb;
    if (abort_.load()) {
      ca.request_abort();
      cb.request_abort();
    }
  }
  const auto t_stream = Clock::now();
  std::exception_ptr error_b;
  std::thread thread_b([&] {
    try {
      res.stream_b = cb.stream(plan.robot_b.trajectory);
      if (!res.stream_b.ok) ca.request_abort();
    } catch (...) {
      error_b = std::current_exception();
      ca.request_abort();
    }
  });
  std::exception_ptr error_a;
  try {
    res.stream_a = ca.stream(plan.robot_a.trajectory);
    if (!res.stream_a.ok) cb.request_abort();
  } catch (...) {
    error_a = std::current_exception();
    cb.request_abort();
  }
  thread_b.join();
  {
    std::lock_guard lock(clients_mutex_);
    client_a_ = client_b_ = nullptr;
  }
  res.stream_seconds = seconds_since(t_stream);
  if (error_a) res.stream_a.fault = "robot A: " + what(error_a);
  if (error_b) res.stream_b.fault = "robot B: " + what(error_b);
  res.aborted = res.stream_a.aborted || res.stream_b.aborted || abort_.load();
  res.ok = res.stream_a.ok && res.stream_b.ok && !error_a && !error_b;
  if (res.ok)
    res.stage = "done";
  else
    res.fault = cause_of_stop(res, abort_.load());
}

MissionResult MissionRunner::run(const policy::Policy& policy, const TargetEstimate& target) {
  MissionResult res;
  res.dry_run = options_.dry_run;
  if (!options_.out_dir.empty()) std::filesystem::create_directories(options_.out_dir);
  if (const auto& motion = options_.mission.tumble.motion; !motion.empty()) {
    res.target_motion = "disturbance";
    res.target_motion_samples = motion.size();
    res.target_motion_duration_s = motion.back().t - motion.front().t;
  }
  Robots robots{model_, model_, testbed_.home_A, testbed_.home_B, nullptr, nullptr};
  if (!options_.dry_run && !probe(res, robots)) return finish(res);
  if (abort_.load()) {
    res.stage = "probe";
    res.aborted = true;
    res.fault = "aborted on request before planning";
    return finish(res);
  }
  MissionPlan mission_plan;
  if (!plan(res, policy, target, robots, mission_plan)) return finish(res);
  if (options_.dry_run) {
    res.ok = true;
    res.stage = "done";
    return finish(res);
  }
  if (abort_.load()) {
    res.aborted = true;
    res.fault = "aborted on request before streaming";
    return finish(res);
  }
  stream(res, mission_plan, robots);
  say(res.ok ? "mission complete" : "mission stopped: " + res.fault);
  return finish(res);
}

}  // namespace freefloat::bridge
