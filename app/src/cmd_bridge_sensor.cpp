// The F/T sensor tools of the testbed (thesis §7.3, docs/bridge.md "F/T
// readings"): `bridge payload-id`, `bridge disturbance`, `bridge
// simulate-readings`.
#include "bridge_cli.hpp"

#include "freefloat/bridge/ft_readings.hpp"
#include "freefloat/bridge/readings_stream.hpp"
#include "freefloat/common/atomic_file.hpp"
#include "freefloat/common/number_list.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace freefloat::app::bridge_cli {
namespace {

struct PayloadIdArgs {
  std::string readings;
  bool tared = false;
  bool json = false;
};

// The payload on robot B's wrist sensor from static readings in several
// poses (gravity.hpp); refusals (too few or too similar poses, bad file)
// are the reader's and identify_payload's messages.
void run_payload_id(const PayloadIdArgs& a) {
  const std::vector<bridge::GravityReading> readings = bridge::read_ft_readings_csv(a.readings);
  bridge::IdentifyOptions options;
  options.estimate_bias = !a.tared;
  const bridge::PayloadFit fit = bridge::identify_payload(readings, options);
  const bridge::Payload& p = fit.payload;
  const auto v = [](const Eigen::Vector3d& x) { return std::vector<double>{x[0], x[1], x[2]}; };
  if (a.json) {
    std::cout << nlohmann::json{{"readings_file", a.readings},
                                {"readings", fit.readings},
                                {"tared", a.tared},
                                {"mass_kg", p.mass},
                                {"cog_m", v(p.cog)},
                                {"bias_force_n", v(p.bias_force)},
                                {"bias_moment_nm", v(p.bias_moment)},
                                {"rms_force_residual_n", fit.rms_force_residual},
                                {"rms_moment_residual_nm", fit.rms_moment_residual}}
                     .dump()
              << std::endl;
    return;
  }
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(3);
  os << "payload:   " << p.mass << " kg, centre of gravity (" << 1e3 * p.cog[0] << ", "
     << 1e3 * p.cog[1] << ", " << 1e3 * p.cog[2] << ") mm in the sensor frame\n";
  if (a.tared) {
    os << "bias:      none (--tared: readings taken after zeroing the sensor)\n";
  } else {
    os << "bias:      force (" << p.bias_force[0] << ", " << p.bias_force[1] << ", "
       << p.bias_force[2] << ") N, moment (" << p.bias_moment[0] << ", " << p.bias_moment[1] << ", "
       << p.bias_moment[2] << ") N·m\n";
  }
  os.precision(4);
  os << "residual:  rms " << fit.rms_force_residual << " N, " << fit.rms_moment_residual
     << " N·m over " << fit.readings << " readings (" << a.readings << ")\n";
  std::cout << os.str() << std::flush;
}

struct DisturbanceArgs {
  std::string readings, out;
  TargetArgs target;
  double delay = 0.0;
  double deadband_force = 0.0, deadband_moment = 0.0;
};

// The target's motion from a stream of F/T readings (disturbance.hpp).
void run_disturbance(const DisturbanceArgs& a) {
  const std::vector<bridge::TimedReading> readings = bridge::read_timed_ft_readings_csv(a.readings);
  const bridge::Payload payload = read_payload_json(a.target.payload);
  const bridge::TargetBody body = target_body(a.target);
  const std::vector<bridge::MotionSample> motion =
      bridge::target_motion(readings, payload, body,
                            {.compensation_delay_s = a.delay,
                             .force_deadband_n = a.deadband_force,
                             .moment_deadband_nm = a.deadband_moment});
  common::write_file_atomically(a.out, bridge::motion_csv(motion));
  const bridge::MotionSample& last = motion.back();
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(4);
  os << "motion:    " << motion.size() << " samples over " << last.t - motion.front().t << " s ("
     << readings.size() << " readings, compensation delay " << a.delay << " s) -> " << a.out << "\n"
     << "final:     moved " << (last.position - body.position).norm() << " m, speed "
     << last.velocity.norm() << " m/s, turning "
     << last.angular_velocity.norm() * 180.0 / std::numbers::pi << " deg/s\n";
  std::cout << os.str() << std::flush;
}

struct SimulateReadingsArgs {
  std::string out, motion_out;
  std::string send_to;  // udp://HOST:PORT of a bridge serve --readings-udp ("" = none)
  TargetArgs target;
  std::vector<std::string> pushes;  // START,END,FX,FY,FZ[,MX,MY,MZ]
  double duration = 0.0, rate = 250.0;
};

bridge::ScriptedPush parse_push(const std::string& text) {
  const std::vector<double> v = common::parse_number_list(text).value_or(std::vector<double>{});
  if (v.size() != 5 && v.size() != 8) {
    throw std::invalid_argument("--push '" + text +
                                "': give START,END,FX,FY,FZ[,MX,MY,MZ] (s, N in the lab frame, "
                                "N·m in the target's axes), finite numbers");
  }
  bridge::ScriptedPush p{.start_s = v[0], .end_s = v[1], .force_lab = {v[2], v[3], v[4]}};
  if (v.size() == 8) p.moment_body = Eigen::Vector3d(v[5], v[6], v[7]);
  return p;
}

// Readings robot B's sensor would give while scripted pushes move the
// target: the sensor loop run without hardware (disturbance.hpp).
void run_simulate_readings(const SimulateReadingsArgs& a) {
  const bridge::Payload payload = read_payload_json(a.target.payload);
  const bridge::TargetBody body = target_body(a.target);
  std::vector<bridge::ScriptedPush> pushes;
  for (const std::string& p : a.pushes) pushes.push_back(parse_push(p));
  const std::vector<bridge::MotionSample> truth = bridge::scripted_motion(body, pushes, a.duration);
  const std::vector<bridge::TimedReading> readings = bridge::readings_of(truth, payload, a.rate);
  if (a.out.empty() && a.send_to.empty()) {
    throw std::invalid_argument("give --out READINGS.csv, --send-to udp://HOST:PORT, or both");
  }
  if (!a.out.empty()) common::write_file_atomically(a.out, bridge::readings_csv(readings));
  if (!a.motion_out.empty()) {
    std::vector<bridge::MotionSample> every_4ms;  // the motion file's usual spacing
    for (std::size_t i = 0; i < truth.size(); i += 4) every_4ms.push_back(truth[i]);
    if ((truth.size() - 1) % 4 != 0) every_4ms.push_back(truth.back());
    common::write_file_atomically(a.motion_out, bridge::motion_csv(every_4ms));
  }
  const bridge::MotionSample& last = truth.back();
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(4);
  os << "readings:  " << readings.size() << " over " << a.duration << " s at " << a.rate << " Hz ("
     << pushes.size() << " pushes)" << (a.out.empty() ? "" : " -> " + a.out) << "\n"
     << "scripted:  moved " << (last.position - body.position).norm() << " m, speed "
     << last.velocity.norm() << " m/s, turning "
     << last.angular_velocity.norm() * 180.0 / std::numbers::pi << " deg/s"
     << (a.motion_out.empty() ? "" : " -> " + a.motion_out) << "\n";
  std::cout << os.str() << std::flush;
  if (!a.send_to.empty()) {
    const bridge::UdpPeer to = bridge::resolve_udp_peer(a.send_to);
    std::cout << "sending:   " << readings.size() << " readings to " << to.to_string()
              << " in real time (" << a.duration << " s)" << std::endl;
    install_stop_handlers();
    bridge::ReadingsStreamer streamer(to, readings);
    while (!streamer.done() && !stop_flag().load())
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::cout << "sent:      " << streamer.sent() << " of " << readings.size() << " readings"
              << std::endl;
  }
}

// `freefloat bridge payload-id`.
CLI::App* add_payload_id_command(CLI::App& bridge) {
  auto payload_args = std::make_shared<PayloadIdArgs>();
  CLI::App* payload = bridge.add_subcommand(
      "payload-id",
      "Identify the payload on robot B's F/T sensor (mass, centre of gravity, sensor bias) from "
      "static readings in several poses (thesis §7.3; docs/bridge.md \"F/T readings\")");
  payload
      ->add_option("--readings", payload_args->readings,
                   "CSV: w_deg,p_deg,r_deg (sensor orientation, FANUC W/P/R), fx_n,fy_n,fz_n, "
                   "tx_nm,ty_nm,tz_nm, optional t_s; one static pose per line")
      ->required()
      ->check(CLI::ExistingFile);
  payload->add_flag("--tared", payload_args->tared,
                    "The readings were taken after zeroing the sensor: fit no bias");
  payload->add_flag("--json", payload_args->json, "One JSON object instead of text");
  payload->callback([payload_args] { run_payload_id(*payload_args); });
  return payload;
}

// `freefloat bridge disturbance`.
CLI::App* add_disturbance_command(CLI::App& bridge) {
  auto dist_args = std::make_shared<DisturbanceArgs>();
  CLI::App* dist = bridge.add_subcommand(
      "disturbance",
      "The tumbling target's motion from a stream of F/T readings: gravity-compensated with the "
      "identified payload, applied to the target as a free rigid body after the compensation "
      "delay (thesis §7.3; docs/bridge.md \"The disturbance model\")");
  dist->add_option("--readings", dist_args->readings,
                   "CSV as for payload-id, with t_s (s, increasing): one reading per line")
      ->required()
      ->check(CLI::ExistingFile);
  add_target_options(dist, dist_args->target, "at the first reading");
  dist->add_option("--delay", dist_args->delay,
                   "Gravity compensation delay t_gc, s: a reading acts that long after it was "
                   "taken")
      ->check(CLI::NonNegativeNumber);
  dist->add_option("--force-deadband", dist_args->deadband_force,
                   "Contact forces below this are noise, N (default 0)")
      ->check(CLI::NonNegativeNumber);
  dist->add_option("--moment-deadband", dist_args->deadband_moment,
                   "Contact moments below this are noise, N·m (default 0)")
      ->check(CLI::NonNegativeNumber);
  dist->add_option("--out", dist_args->out, "MOTION.csv to write")->required();
  dist->callback([dist_args] { run_disturbance(*dist_args); });
  return dist;
}

// `freefloat bridge simulate-readings`.
CLI::App* add_simulate_readings_command(CLI::App& bridge) {
  auto sim_readings = std::make_shared<SimulateReadingsArgs>();
  CLI::App* simr = bridge.add_subcommand(
      "simulate-readings",
      "Readings robot B's F/T sensor would give while scripted pushes move the target (payload "
      "weight and bias included), to run the sensor loop without hardware (docs/bridge.md)");
  add_target_options(simr, sim_readings->target, "at t = 0");
  simr->add_option("--push", sim_readings->pushes,
                   "START,END,FX,FY,FZ[,MX,MY,MZ]: a push from START to END s, force in N "
                   "(lab) through the CoG, moment in N·m (target axes); repeatable")
      ->required();
  simr->add_option("--duration", sim_readings->duration, "Seconds of readings from t = 0")
      ->required()
      ->check(CLI::PositiveNumber);
  simr->add_option("--rate", sim_readings->rate, "Readings per second (default 250)")
      ->check(CLI::Range(0.001, 10000.0));
  simr->add_option("--out", sim_readings->out, "READINGS.csv to write");
  simr->add_option("--send-to", sim_readings->send_to,
                   "Also (or instead) send the readings in real time, one datagram each, to a "
                   "`bridge serve --readings-udp` at udp://HOST:PORT");
  simr->add_option("--motion-out", sim_readings->motion_out,
                   "Also write the scripted (true) motion as MOTION.csv");
  simr->callback([sim_readings] { run_simulate_readings(*sim_readings); });
  return simr;
}

}  // namespace

std::vector<CLI::App*> add_sensor_commands(CLI::App& bridge) {
  return {add_payload_id_command(bridge), add_disturbance_command(bridge),
          add_simulate_readings_command(bridge)};
}

}  // namespace freefloat::app::bridge_cli
