// Registration of the subcommands of `freefloat`, one function per module.
// Each adds its subcommands (with their callbacks) to the app. A callback
// that fails throws; main() prints the message and exits with status 1.
#pragma once

#include <CLI/CLI.hpp>

namespace freefloat::app {

void register_physics_commands(CLI::App& app);  // rollout            (cmd_physics.cpp)
void register_envs_commands(CLI::App& app, CLI::App& bench);  // bench env (cmd_envs.cpp)
void register_policy_commands(CLI::App& app,
                              CLI::App& bench);  // export, bench policy (cmd_policy.cpp)
void register_learner_commands(CLI::App& app,
                               CLI::App& bench);  // train, bench learner (cmd_learner.cpp)

}  // namespace freefloat::app
