// Typed, validated reading of YAML configuration.
//
// Every config file of freefloat (model descriptions, scenarios, training
// options) is read through ConfigMap. It checks types and ranges, fills
// documented defaults, and remembers which keys were read so that finish()
// can reject unknown keys (a misspelt key must never be silently ignored).
// Errors name the file, the line, the key path, the value and the allowed
// range, so that the user can fix the file without reading code.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace freefloat::common {

// Thrown for any invalid configuration; what() is a complete, user-facing message.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Closed interval [min, max] for numeric keys.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  static Range at_least(double lo) { return {lo, std::numeric_limits<double>::infinity()}; }
  static Range positive() {
    return {std::numeric_limits<double>::min(), std::numeric_limits<double>::infinity()};
  }
};

// A view of one YAML mapping. Cheap to copy (shares the parsed document).
class ConfigMap {
 public:
  // Parses YAML text; `source` names it in errors (a file name or "built-in model ffsm6").
  static ConfigMap parse(std::string_view yaml_text, std::string source);
  // Reads and parses a file; a missing or unreadable file is a ConfigError.
  static ConfigMap parse_file(const std::string& path);

  ConfigMap(const ConfigMap&);
  ConfigMap& operator=(const ConfigMap&);
  ~ConfigMap();

  bool has(std::string_view key) const;
  std::vector<std::string> keys() const;

  double number(std::string_view key, double fallback, Range range = {}) const;
  double required_number(std::string_view key, Range range = {}) const;
  std::int64_t integer(std::string_view key, std::int64_t fallback, Range range = {}) const;
  std::int64_t required_integer(std::string_view key, Range range = {}) const;
  bool boolean(std::string_view key, bool fallback) const;
  std::string string(std::string_view key, std::string fallback) const;
  std::string required_string(std::string_view key) const;
  // A string that must be one of `choices`.
  std::string choice(std::string_view key, std::string fallback,
                     const std::vector<std::string>& choices) const;
  // A fixed-length numeric list, e.g. `axis: [0, 0, 1]`.
  Eigen::VectorXd vector(std::string_view key, Eigen::Index size, const Eigen::VectorXd& fallback,
                         Range range = {}) const;
  Eigen::VectorXd required_vector(std::string_view key, Eigen::Index size, Range range = {}) const;
  std::vector<double> numbers(std::string_view key) const;  // any length; empty if absent

  ConfigMap child(std::string_view key) const;              // required nested mapping
  ConfigMap child_or_empty(std::string_view key) const;     // an empty mapping if absent
  std::vector<ConfigMap> list(std::string_view key) const;  // required list of mappings
  // The value of `key` re-emitted as YAML text ("" if absent), for blocks
  // that another loader interprets (e.g. scenario overrides).
  std::string yaml_text(std::string_view key) const;

  // Throws ConfigError listing every key of this mapping that was never read.
  // Call it once all keys were read; nested maps check themselves.
  void finish() const;

  // "file.yaml: reward.k_d" style location of a key, for callers' own errors.
  std::string where(std::string_view key) const;
  [[noreturn]] void fail(std::string_view key, const std::string& message) const;

 private:
  struct Impl;
  ConfigMap(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

// Lays the YAML mapping `overlay` over the mapping `base` and returns the
// result as YAML text: a key whose value is a mapping on both sides merges
// key by key; any other overlay value (scalar, list, or a mapping over a
// non-mapping) replaces the base's. Keys are not checked here: the merged
// text goes through the usual loader, which rejects unknown ones. Throws
// ConfigError naming the source when either is not YAML or not a mapping.
// Comments of both are dropped.
std::string merge_yaml(std::string_view base, const std::string& base_source,
                       std::string_view overlay, const std::string& overlay_source);

}  // namespace freefloat::common
