// Placeholder registration; the report module's engineer replaces this body.
#include "commands.hpp"

namespace freefloat::app {
void register_report_commands(CLI::App&) {}
}  // namespace freefloat::app
