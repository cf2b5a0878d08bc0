#include "commands.hpp"

namespace freefloat::app {
void register_physics_commands(CLI::App&) {}
}  // namespace freefloat::app
