#include "commands.hpp"

namespace freefloat::app {
void register_learner_commands(CLI::App&, CLI::App&) {}
}  // namespace freefloat::app
