// Registration of the subcommands of `freefloat`, one function per module.
// Each adds its subcommands (with their callbacks) to the app. A callback
// that fails throws; main() prints the message and exits with status 1.
#pragma once

#include <CLI/CLI.hpp>

namespace freefloat::app {

// rollout (cmd_physics.cpp)
void register_physics_commands(CLI::App& app);
// bench env (cmd_envs.cpp)
void register_envs_commands(CLI::App& app, CLI::App& bench);
// export, policy-info, bench policy (cmd_policy.cpp)
void register_policy_commands(CLI::App& app, CLI::App& bench);
// train, bench learner (cmd_learner.cpp)
void register_learner_commands(CLI::App& app, CLI::App& bench);
// evaluate (cmd_evaluator.cpp)
void register_evaluator_commands(CLI::App& app);
// train (cmd_training.cpp)
void register_training_commands(CLI::App& app);
// keygen, bench ingest (cmd_transport.cpp)
void register_transport_commands(CLI::App& app, CLI::App& bench);

// learner, actor, evaluator, status, pull (cmd_services.cpp)
void register_services_commands(CLI::App& app);

// bridge, bridge serve, robot-sim (cmd_bridge.cpp)
void register_bridge_commands(CLI::App& app);
// report (cmd_report.cpp)
void register_report_commands(CLI::App& app);
// reproduce, bench learning (cmd_reproduce.cpp)
void register_reproduce_commands(CLI::App& app, CLI::App& bench);
// reachability (cmd_reachability.cpp)
void register_reachability_commands(CLI::App& app);

}  // namespace freefloat::app
