#include "commands.hpp"

namespace freefloat::app {
void register_policy_commands(CLI::App&, CLI::App&) {}
}  // namespace freefloat::app
