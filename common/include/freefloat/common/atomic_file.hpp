// Crash-safe file writes: write to a temporary name beside the target,
// fsync, then rename over it and fsync the directory, so a reader never sees a
// half-written file and a power cut keeps the old or the new one.
#pragma once

#include <string>
#include <string_view>

namespace freefloat::common {

// Throws std::runtime_error naming the path and the OS error on failure.
void write_file_atomically(const std::string& path, std::string_view contents);

// Reads a whole file; throws std::runtime_error naming the path if it cannot.
std::string read_file(const std::string& path);

}  // namespace freefloat::common
