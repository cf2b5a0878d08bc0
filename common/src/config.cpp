#include "freefloat/common/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace freefloat::common {

struct ConfigMap::Impl {
  YAML::Node node;
  std::string source;  // file name or description of the text
  std::string path;    // key path of this mapping inside the document, "" at the top
  mutable std::set<std::string> read_keys;
};

namespace {

std::string join_path(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string line_of(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  if (mark.line < 0) return "";
  return " (line " + std::to_string(mark.line + 1) + ")";
}

std::string format_number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::string describe_range(const Range& r) {
  const bool has_min = std::isfinite(r.min);
  const bool has_max = std::isfinite(r.max);
  if (has_min && has_max) return "[" + format_number(r.min) + ", " + format_number(r.max) + "]";
  if (has_min) return ">= " + format_number(r.min);
  if (has_max) return "<= " + format_number(r.max);
  return "any finite number";
}

YAML::Node load_mapping(std::string_view text, const std::string& source) {
  YAML::Node node;
  try {
    node = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": not valid YAML: " + e.what());
  }
  if (node.IsNull()) return YAML::Node(YAML::NodeType::Map);
  if (!node.IsMap())
    throw ConfigError(source + ": expected a mapping of key: value pairs at the top level");
  return node;
}

}  // namespace

ConfigMap::ConfigMap(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
ConfigMap::ConfigMap(const ConfigMap&) = default;
ConfigMap& ConfigMap::operator=(const ConfigMap&) = default;
ConfigMap::~ConfigMap() = default;

ConfigMap ConfigMap::parse(std::string_view yaml_text, std::string source) {
  auto impl = std::make_shared<Impl>();
  impl->source = std::move(source);
  impl->node = load_mapping(yaml_text, impl->source);
  return ConfigMap(std::move(impl));
}

ConfigMap ConfigMap::parse_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ConfigError(path + ": cannot open config file (does it exist and is it readable?)");
  std::ostringstream text;
  text << in.rdbuf();
  return parse(text.str(), path);
}

std::string ConfigMap::where(std::string_view key) const {
  const YAML::Node value = impl_->node[std::string(key)];
  return impl_->source + ": " + join_path(impl_->path, key) +
         (value ? line_of(value) : line_of(impl_->node));
}

void ConfigMap::fail(std::string_view key, const std::string& message) const {
  throw ConfigError(where(key) + ": " + message);
}

bool ConfigMap::has(std::string_view key) const {
  return static_cast<bool>(impl_->node[std::string(key)]);
}

std::vector<std::string> ConfigMap::keys() const {
  std::vector<std::string> out;
  for (const auto& kv : impl_->node) out.push_back(kv.first.as<std::string>());
  return out;
}

namespace {

double to_number(const ConfigMap& map, std::string_view key, const YAML::Node& value) {
  if (!value.IsScalar())
    map.fail(key,
             "expected a number, got a " + std::string(value.IsSequence() ? "list" : "mapping"));
  double v = 0.0;
  try {
    v = value.as<double>();
  } catch (const YAML::Exception&) {
    map.fail(key, "expected a number, got '" + value.Scalar() + "'");
  }
  if (!std::isfinite(v)) map.fail(key, "expected a finite number, got '" + value.Scalar() + "'");
  return v;
}

void check_range(const ConfigMap& map, std::string_view key, double v, const Range& range) {
  if (v < range.min || v > range.max) {
    map.fail(key,
             "value " + format_number(v) + " is out of range; allowed: " + describe_range(range));
  }
}

}  // namespace

double ConfigMap::number(std::string_view key, double fallback, Range range) const {
  impl_->read_keys.insert(std::string(key));
  const YAML::Node value = impl_->node[std::string(key)];
  if (!value || value.IsNull()) return fallback;
  const double v = to_number(*this, key, value);
  check_range(*this, key, v, range);
  return v;
}

double ConfigMap::required_number(std::string_view key, Range range) const {
  if (!has(key))
    fail(key, "required key is missing (a number, allowed: " + describe_range(range) + ")");
  return number(key, 0.0, range);
}

std::int64_t ConfigMap::integer(std::string_view key, std::int64_t fallback, Range range) const {
  impl_->read_keys.insert(std::string(key));
  const YAML::Node value = impl_->node[std::string(key)];
  if (!value || value.IsNull()) return fallback;
  const double v = to_number(*this, key, value);
  if (std::floor(v) != v || std::abs(v) > 9.0e15) {
    fail(key, "expected a whole number, got '" + value.Scalar() + "'");
  }
  check_range(*this, key, v, range);
  return static_cast<std::int64_t>(v);
}

std::int64_t ConfigMap::required_integer(std::string_view key, Range range) const {
  if (!has(key))
    fail(key, "required key is missing (a whole number, allowed: " + describe_range(range) + ")");
  return integer(key, 0, range);
}

bool ConfigMap::boolean(std::string_view key, bool fallback) const {
  impl_->read_keys.insert(std::string(key));
  const YAML::Node value = impl_->node[std::string(key)];
  if (!value || value.IsNull()) return fallback;
  if (!value.IsScalar()) fail(key, "expected true or false");
  try {
    return value.as<bool>();
  } catch (const YAML::Exception&) {
    fail(key, "expected true or false, got '" + value.Scalar() + "'");
  }
}

std::string ConfigMap::string(std::string_view key, std::string fallback) const {
  impl_->read_keys.insert(std::string(key));
  const YAML::Node value = impl_->node[std::string(key)];
  if (!value || value.IsNull()) return fallback;
  if (!value.IsScalar()) fail(key, "expected a string");
  return value.Scalar();
}

std::string ConfigMap::required_string(std::string_view key) const {
  if (!has(key)) fail(key, "required key is missing (a string)");
  return string(key, "");
}

std::string ConfigMap::choice(std::string_view key, std::string fallback,
                              const std::vector<std::string>& choices) const {
  std::string v = string(key, std::move(fallback));
  for (const auto& c : choices) {
    if (c == v) return v;
  }
  std::string allowed;
  for (const auto& c : choices) allowed += (allowed.empty() ? "" : ", ") + c;
  fail(key, "'" + v + "' is not one of: " + allowed);
}

std::vector<double> ConfigMap::numbers(std::string_view key) const {
  impl_->read_keys.insert(std::string(key));
  const YAML::Node value = impl_->node[std::string(key)];
  std::vector<double> out;
  if (!value || value.IsNull()) return out;
  if (!value.IsSequence()) fail(key, "expected a list of numbers, e.g. [0, 0, 1]");
  for (std::size_t i = 0; i < value.size(); ++i) {
    const YAML::Node item = value[i];
    double v = 0.0;
    try {
      v = item.as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "element " + std::to_string(i) + " is not a number");
    }
    if (!std::isfinite(v)) fail(key, "element " + std::to_string(i) + " is not finite");
    out.push_back(v);
  }
  return out;
}

Eigen::VectorXd ConfigMap::vector(std::string_view key, Eigen::Index size,
                                  const Eigen::VectorXd& fallback, Range range) const {
  if (!has(key)) {
    impl_->read_keys.insert(std::string(key));
    return fallback;
  }
  const std::vector<double> values = numbers(key);
  if (static_cast<Eigen::Index>(values.size()) != size) {
    fail(key, "expected a list of " + std::to_string(size) + " numbers, got " +
                  std::to_string(values.size()));
  }
  Eigen::VectorXd out(size);
  for (Eigen::Index i = 0; i < size; ++i) {
    if (values[i] < range.min || values[i] > range.max) {
      fail(key, "element " + std::to_string(i) + " = " + format_number(values[i]) +
                    " is out of range; allowed: " + describe_range(range));
    }
    out[i] = values[i];
  }
  return out;
}

Eigen::VectorXd ConfigMap::required_vector(std::string_view key, Eigen::Index size,
                                           Range range) const {
  if (!has(key))
    fail(key, "required key is missing (a list of " + std::to_string(size) + " numbers)");
  return vector(key, size, Eigen::VectorXd::Zero(size), range);
}

ConfigMap ConfigMap::child(std::string_view key) const {
  if (!has(key)) fail(key, "required section is missing");
  return child_or_empty(key);
}

ConfigMap ConfigMap::child_or_empty(std::string_view key) const {
  impl_->read_keys.insert(std::string(key));
  auto impl = std::make_shared<Impl>();
  impl->source = impl_->source;
  impl->path = join_path(impl_->path, key);
  const YAML::Node value = impl_->node[std::string(key)];
  if (!value || value.IsNull()) {
    impl->node = YAML::Node(YAML::NodeType::Map);
  } else if (!value.IsMap()) {
    fail(key, "expected a section of key: value pairs");
  } else {
    impl->node = value;
  }
  return ConfigMap(std::move(impl));
}

std::vector<ConfigMap> ConfigMap::list(std::string_view key) const {
  impl_->read_keys.insert(std::string(key));
  const YAML::Node value = impl_->node[std::string(key)];
  if (!value) fail(key, "required list is missing");
  if (!value.IsSequence()) fail(key, "expected a list of sections (each item starting with '- ')");
  std::vector<ConfigMap> out;
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (!value[i].IsMap())
      fail(key, "item " + std::to_string(i) + " is not a section of key: value pairs");
    auto impl = std::make_shared<Impl>();
    impl->source = impl_->source;
    impl->path = join_path(impl_->path, key) + "[" + std::to_string(i) + "]";
    impl->node = value[i];
    out.push_back(ConfigMap(std::move(impl)));
  }
  return out;
}

std::string ConfigMap::yaml_text(std::string_view key) const {
  impl_->read_keys.insert(std::string(key));
  const YAML::Node value = impl_->node[std::string(key)];
  if (!value || value.IsNull()) return "";
  YAML::Emitter out;
  out << value;
  return out.c_str();
}

void ConfigMap::finish() const {
  std::string unknown;
  for (const auto& kv : impl_->node) {
    const std::string key = kv.first.as<std::string>();
    if (!impl_->read_keys.count(key)) {
      unknown += (unknown.empty() ? "'" : ", '") + key + "'" + line_of(kv.first);
    }
  }
  if (unknown.empty()) return;
  std::string known;
  for (const auto& k : impl_->read_keys) known += (known.empty() ? "" : ", ") + k;
  throw ConfigError(impl_->source + ": unknown key " + unknown + " in " +
                    (impl_->path.empty() ? std::string("the top level") : "'" + impl_->path + "'") +
                    "; known keys here: " + known);
}

namespace {

void merge_into(YAML::Node base, const YAML::Node& overlay) {
  for (const auto& kv : overlay) {
    const std::string key = kv.first.as<std::string>();
    YAML::Node target = base[key];
    if (kv.second.IsMap() && target.IsMap()) {
      merge_into(target, kv.second);
    } else {
      base[key] = YAML::Clone(kv.second);
    }
  }
}

}  // namespace

std::string merge_yaml(std::string_view base, const std::string& base_source,
                       std::string_view overlay, const std::string& overlay_source) {
  YAML::Node merged = YAML::Clone(load_mapping(base, base_source));
  try {
    merge_into(merged, load_mapping(overlay, overlay_source));
  } catch (const YAML::Exception& e) {
    throw ConfigError(overlay_source + ": cannot be laid over " + base_source + ": " + e.what());
  }
  YAML::Emitter out;
  out << merged;
  return std::string(out.c_str()) + "\n";
}

}  // namespace freefloat::common
