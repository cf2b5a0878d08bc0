// `freefloat rollout` (spec §7: open-loop torque playback for the
// independent-simulator check) and `freefloat bench physics` (speed, and with
// --study the substep / ERP convergence study of docs/physics.md).
#include "commands.hpp"

#include "freefloat/common/atomic_file.hpp"
#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/rollout.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::app {
namespace {

struct RolloutArgs {
  std::string model = "ffsm6";
  std::string torques;
  std::string out;
  double dt = 0.0;   // 0: the preset's (spec §3: 0.025 s)
  int substeps = 0;  // 0: the preset's
  std::string physics = "default";
};

envs::PhysicsOptions physics_options(const std::string& preset, const envs::ModelDescription& model,
                                     double dt, int substeps) {
  envs::PhysicsOptions o = envs::PhysicsOptions::preset(preset, model);
  if (dt != 0.0) o.control_dt = dt;
  if (substeps != 0) o.substeps = substeps;
  o.validate();
  return o;
}

void run_rollout(const RolloutArgs& a) {
  const envs::ModelDescription model = envs::load_model(a.model);
  const envs::PhysicsOptions options = physics_options(a.physics, model, a.dt, a.substeps);
  const envs::TorqueTable table = envs::read_torque_csv(a.torques, model, options.control_dt);
  envs::Physics physics(model, options);
  common::write_file_atomically(a.out, envs::rollout_csv(physics, table));
}

// One recorded trajectory: the state after every control step.
struct Trajectory {
  std::vector<envs::ArmState> states;
  double seconds = 0.0;      // wall time of the stepping alone
  double cpu_seconds = 0.0;  // thread CPU time of the whole loop (robust on a shared host)
  double max_violation = 0.0;
};

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Trajectory simulate(const envs::ModelDescription& model, const envs::PhysicsOptions& options,
                    const envs::TorqueTable& table) {
  envs::Physics physics(model, options);
  Trajectory tr;
  tr.states.resize(table.u.size() + 1);
  physics.read_state(tr.states[0]);
  // Timed: step + read_state, what an environment step costs in physics.
  double busy = 0.0, cpu = 0.0;
  for (std::size_t k = 0; k < table.u.size(); ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_seconds();
    physics.step(table.u[k]);
    physics.read_state(tr.states[k + 1]);
    cpu += thread_cpu_seconds() - c0;
    busy += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    tr.max_violation = std::max(tr.max_violation, physics.constraint_violation());
  }
  tr.seconds = busy;
  tr.cpu_seconds = cpu;
  return tr;
}

struct Errors {
  double joint = 0.0, ee = 0.0, p = 0.0, l = 0.0, energy = 0.0, peak_rate = 0.0;
};

// Errors of `tr` against `ref` (max over the trajectory), conservation
// errors of `tr` alone, and the energy balance |dKE - sum u.dq| (exact for
// torques held over a step).
Errors compare(const Trajectory& tr, const Trajectory* ref, const envs::TorqueTable& table) {
  Errors e;
  const envs::ArmState& s0 = tr.states.front();
  double work = 0.0;
  for (std::size_t k = 0; k < tr.states.size(); ++k) {
    const envs::ArmState& s = tr.states[k];
    if (ref != nullptr) {
      e.joint = std::max(e.joint, (s.q - ref->states[k].q).cwiseAbs().maxCoeff());
      e.ee = std::max(e.ee, (s.ee.position - ref->states[k].ee.position).norm());
    }
    e.p = std::max(e.p, (s.linear_momentum - s0.linear_momentum).norm());
    e.l = std::max(e.l, (s.angular_momentum - s0.angular_momentum).norm());
    e.peak_rate = std::max(e.peak_rate, s.dq.cwiseAbs().maxCoeff());
    if (k > 0) work += table.u[k - 1].dot(s.q - tr.states[k - 1].q);
    e.energy = std::max(e.energy, std::abs(s.kinetic_energy - s0.kinetic_energy - work));
  }
  return e;
}

struct BenchArgs {
  std::string model = "ffsm6";
  bool study = false;
  int steps = 400;
  int seeds = 3;
  int reference_substeps = 1000;
};

const char* gyro_name(envs::Gyroscopic g) {
  switch (g) {
    case envs::Gyroscopic::kImplicit:
      return "implicit";
    case envs::Gyroscopic::kExtrapolated:
      return "extrapolated";
    case envs::Gyroscopic::kOde:
      return "ode";
    case envs::Gyroscopic::kOff:
      return "off";
  }
  return "?";
}

nlohmann::json describe(const envs::PhysicsOptions& o) {
  return {{"substeps", o.substeps}, {"gyroscopic", gyro_name(o.gyroscopic)},
          {"leapfrog", o.leapfrog}, {"finite_rotation", o.finite_rotation},
          {"erp", o.erp},           {"cfm", o.cfm}};
}

// Runs `options` on every seed's torques; prints the worst errors against
// the seed's reference as one JSON line.
void study_line(const std::string& study, const envs::ModelDescription& model,
                const envs::PhysicsOptions& options, const std::vector<envs::TorqueTable>& tables,
                const std::vector<Trajectory>& refs) {
  Errors worst;
  double seconds = 0.0, cpu_seconds = 0.0, violation = 0.0;
  long steps = 0;
  for (std::size_t i = 0; i < tables.size(); ++i) {
    const Trajectory tr = simulate(model, options, tables[i]);
    const Errors e = compare(tr, &refs[i], tables[i]);
    worst.joint = std::max(worst.joint, e.joint);
    worst.ee = std::max(worst.ee, e.ee);
    worst.p = std::max(worst.p, e.p);
    worst.l = std::max(worst.l, e.l);
    worst.energy = std::max(worst.energy, e.energy);
    worst.peak_rate = std::max(worst.peak_rate, e.peak_rate);
    violation = std::max(violation, tr.max_violation);
    seconds += tr.seconds;
    cpu_seconds += tr.cpu_seconds;
    steps += static_cast<long>(tables[i].u.size());
  }
  nlohmann::json j = {{"bench", "physics"},
                      {"study", study},
                      {"model", model.name},
                      {"options", describe(options)},
                      {"max_joint_error_rad", worst.joint},
                      {"max_ee_error_m", worst.ee},
                      {"max_linear_momentum_drift", worst.p},
                      {"max_angular_momentum_drift", worst.l},
                      {"max_energy_balance_error_j", worst.energy},
                      {"max_hinge_violation_m", violation},
                      {"peak_joint_rate", worst.peak_rate},
                      {"us_per_control_step", 1e6 * seconds / static_cast<double>(steps)},
                      {"cpu_us_per_control_step", 1e6 * cpu_seconds / static_cast<double>(steps)}};
  std::cout << j.dump() << std::endl;
}

void run_bench_physics(const BenchArgs& a) {
  const envs::ModelDescription model = envs::load_model(a.model);
  const double dt = envs::PhysicsOptions{}.control_dt;
  std::vector<envs::TorqueTable> tables;
  for (int s = 0; s < a.seeds; ++s) {
    tables.push_back(
        envs::moderate_torques(model, 1000 + static_cast<std::uint64_t>(s), a.steps, dt));
  }
  if (!a.study) {
    // Speed of the presets: the same 10 s rollouts, stepping time only.
    for (const char* preset : {"default", "fast"}) {
      const envs::PhysicsOptions o = envs::PhysicsOptions::preset(preset, model);
      double seconds = 0.0, cpu_seconds = 0.0;
      long steps = 0;
      for (const auto& t : tables) {
        const Trajectory tr = simulate(model, o, t);
        seconds += tr.seconds;
        cpu_seconds += tr.cpu_seconds;
        steps += static_cast<long>(t.u.size());
      }
      const double us = 1e6 * seconds / static_cast<double>(steps);
      const double cpu_us = 1e6 * cpu_seconds / static_cast<double>(steps);
      nlohmann::json j = {{"bench", "physics"},
                          {"model", model.name},
                          {"preset", preset},
                          {"options", describe(o)},
                          {"us_per_control_step", us},
                          {"control_steps_per_s", 1e6 / us},
                          {"cpu_us_per_control_step", cpu_us},
                          {"control_steps_per_cpu_s", 1e6 / cpu_us}};
      std::cout << j.dump() << std::endl;
    }
    return;
  }
  // Reference: the default scheme at a very small substep; its own
  // convergence is shown by the line for half the reference's substeps.
  envs::PhysicsOptions ref_options;
  ref_options.substeps = a.reference_substeps;
  std::vector<Trajectory> refs;
  for (const auto& t : tables) refs.push_back(simulate(model, ref_options, t));
  {
    envs::PhysicsOptions half = ref_options;
    half.substeps = a.reference_substeps / 2;
    study_line("reference-check", model, half, tables, refs);
  }
  // The presets as this model gets them (default_substeps of the model file).
  for (const char* preset : {"default", "fast"}) {
    study_line(std::string("preset-") + preset, model, envs::PhysicsOptions::preset(preset, model),
               tables, refs);
  }
  // The default scheme (as PhysicsOptions{} has it) over substeps ...
  for (const int n : {2, 4, 5, 6, 8, 10, 12, 16, 20, 25, 50, 100}) {
    envs::PhysicsOptions o;
    o.substeps = n;
    study_line("substeps", model, o, tables, refs);
  }
  // ... and the alternatives at ODE's default ERP 0.2.
  for (const envs::Gyroscopic g :
       {envs::Gyroscopic::kExtrapolated, envs::Gyroscopic::kImplicit, envs::Gyroscopic::kOde}) {
    for (const bool leapfrog : {true, false}) {
      if (!leapfrog && g == envs::Gyroscopic::kExtrapolated) continue;
      for (const int n : {5, 10, 20, 25, 50}) {
        envs::PhysicsOptions o;
        o.substeps = n;
        o.gyroscopic = g;
        o.leapfrog = leapfrog;
        o.erp = 0.2;
        study_line("scheme", model, o, tables, refs);
      }
    }
  }
  for (const double erp : {0.1, 0.2, 0.5, 0.8, 0.9, 1.0}) {
    for (const double cfm : {1e-10, 1e-6}) {
      envs::PhysicsOptions o;
      o.erp = erp;
      o.cfm = cfm;
      study_line("erp-cfm", model, o, tables, refs);
    }
  }
  envs::PhysicsOptions no_finite;
  no_finite.finite_rotation = false;
  study_line("finite-rotation-off", model, no_finite, tables, refs);
}

}  // namespace

void register_physics_commands(CLI::App& app) {
  auto ra = std::make_shared<RolloutArgs>();
  CLI::App* r = app.add_subcommand(
      "rollout", "Play a torque sequence open-loop and record the motion (spec §7)");
  r->add_option("--model", ra->model, "Built-in model name or description file path")
      ->capture_default_str();
  r->add_option("--torques", ra->torques, "IN.csv: header t,u1,...,un; one row per control step")
      ->required();
  r->add_option("--out", ra->out, "OUT.csv to write (spec §7 columns)")->required();
  r->add_option("--dt", ra->dt, "Control step in s (default: the preset's, 0.025)");
  r->add_option("--substeps", ra->substeps,
                "ODE substeps per control step (default: the preset's)");
  r->add_option("--physics", ra->physics, "Physics preset: default (accuracy) or fast (training)")
      ->check(CLI::IsMember({"default", "fast"}))
      ->capture_default_str();
  r->callback([ra] { run_rollout(*ra); });

  // main() creates `bench` before the modules register; attach to it.
  CLI::App* bench = nullptr;
  try {
    bench = app.get_subcommand("bench");
  } catch (const CLI::OptionNotFound&) {
    bench = &app;
  }
  auto ba = std::make_shared<BenchArgs>();
  CLI::App* b = bench->add_subcommand(
      "physics", "Physics speed (JSON lines); --study: substep/ERP convergence (docs/physics.md)");
  b->add_option("--model", ba->model, "Built-in model name or description file path")
      ->capture_default_str();
  b->add_flag("--study", ba->study, "Run the accuracy study against a converged reference");
  b->add_option("--steps", ba->steps, "Control steps per rollout")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  b->add_option("--seeds", ba->seeds, "Torque profiles (seeds) per setting")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  b->add_option("--reference-substeps", ba->reference_substeps, "Substeps of the reference run")
      ->check(CLI::Range(2, 100000))
      ->capture_default_str();
  b->callback([ba] { run_bench_physics(*ba); });
}

}  // namespace freefloat::app
