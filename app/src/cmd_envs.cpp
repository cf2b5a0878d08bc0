#include "commands.hpp"

namespace freefloat::app {
void register_envs_commands(CLI::App&, CLI::App&) {}
}  // namespace freefloat::app
