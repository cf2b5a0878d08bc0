// freefloat: training and deployment of RL controllers for free-floating
// space manipulators. See README.md and docs/.
#include "commands.hpp"

#include <CLI/CLI.hpp>

#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"freefloat: RL controllers for free-floating space manipulators", "freefloat"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "freefloat 0.1.0");
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks; each prints one JSON object per line");
  bench->require_subcommand(1);

  freefloat::app::register_physics_commands(app);
  freefloat::app::register_envs_commands(app, *bench);
  freefloat::app::register_policy_commands(app, *bench);
  freefloat::app::register_learner_commands(app, *bench);
  freefloat::app::register_evaluator_commands(app);
  freefloat::app::register_training_commands(app);
  freefloat::app::register_transport_commands(app, *bench);
  freefloat::app::register_services_commands(app);
  freefloat::app::register_bridge_commands(app);
  freefloat::app::register_report_commands(app);
  freefloat::app::register_reproduce_commands(app, *bench);
  freefloat::app::register_reachability_commands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "freefloat: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
