// Placeholder registration; the bridge module's engineer replaces this body.
#include "commands.hpp"

namespace freefloat::app {
void register_bridge_commands(CLI::App&) {}
}  // namespace freefloat::app
