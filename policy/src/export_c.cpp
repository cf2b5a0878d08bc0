// C header export: everything a flight computer needs to run the policy,
// in one C99 header with no allocation and no library beyond <math.h>.
#include "freefloat/policy/export.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace freefloat::policy {
namespace {

// A C float literal that reads back as exactly `v` (9 significant digits
// round-trip any float); "1" would not be a float literal, so add ".0".
std::string c_float(float v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  std::string s = buf;
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s + "f";
}

void emit_array(std::ostringstream& os, const std::string& name, const std::string& size_expr,
                const float* data, Eigen::Index count, const std::string& comment) {
  os << "/* " << comment << " */\n";
  os << "static const float " << name << "[" << size_expr << "] = {";
  for (Eigen::Index i = 0; i < count; ++i) {
    os << (i % 8 == 0 ? "\n    " : " ") << c_float(data[i]) << (i + 1 < count ? "," : "");
  }
  os << "\n};\n\n";
}

// Text safe inside a /* */ comment.
std::string comment_safe(std::string s) {
  for (std::size_t p = s.find("*/"); p != std::string::npos; p = s.find("*/"))
    s.replace(p, 2, "* /");
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}

// The header comment's usage lines: one call per control step, or a
// decision every `interval` steps held in between.
std::string usage(const std::string& prefix, const std::string& upper, int interval) {
  std::ostringstream os;
  os << " *   float torques[" << upper << "_ACTION_SIZE];\n";
  if (interval == 1) {
    os << " *   if (" << prefix
       << "_forward(obs, torques) != 0) { ...non-finite observation... }\n";
  } else {
    os << " *   float decision[" << upper << "_ACTION_SIZE];\n"
       << " *   every control step k (k = 0 at the episode start):\n"
       << " *     if (k % " << upper << "_DECISION_INTERVAL == 0 &&\n"
       << " *         " << prefix
       << "_decide(obs, decision) != 0) { ...non-finite observation... }\n"
       << " *     " << prefix << "_control(obs, decision, torques);\n"
       << " * The network decides every " << interval
       << " control steps and its decision is held in between;\n"
       << " * the torques follow the current observation on every step (Controller).\n";
  }
  os << " *\n";
  return os.str();
}

// The names one export uses: `prefix` for functions and arrays, `upper`
// for macros.
struct Names {
  std::string prefix, upper;
};

Names checked_names(const std::string& prefix) {
  const bool ident = !prefix.empty() && !std::isdigit(static_cast<unsigned char>(prefix[0])) &&
                     std::all_of(prefix.begin(), prefix.end(), [](char c) {
                       return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
                     });
  if (!ident) {
    throw std::invalid_argument("C export prefix \"" + prefix +
                                "\" is not a C identifier (letters, digits and '_', not starting "
                                "with a digit)");
  }
  std::string upper = prefix;
  std::transform(upper.begin(), upper.end(), upper.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return {prefix, upper};
}

// The widest layer, for the two stack buffers of the forward pass.
Eigen::Index max_width(const NetworkWeights& net) {
  Eigen::Index width = net.input_size();
  for (const DenseLayer& l : net.layers) width = std::max(width, l.weight.rows());
  return width;
}

// The header comment: usage, what it computes, the snapshot's identity and
// the observation and action layouts; then the guard and the size macros.
void emit_preamble(std::ostringstream& os, const PolicySnapshot& snapshot, const Names& n) {
  const NetworkWeights& net = snapshot.network;
  const SnapshotMetadata& meta = snapshot.metadata;
  os << "/* " << n.prefix << ".h: a freefloat policy, exported by `freefloat export --format c`.\n"
     << " * C99, no dependencies beyond <math.h> (link with -lm), no allocation.\n"
     << " *\n"
     << usage(n.prefix, n.upper, snapshot.decision_interval)
     << " * Computes torque = limit * tanh(MLP(clamp((obs - mean) / stddev, -clip, clip)))"
     << (snapshot.rate_feedback.empty()
             ? ",\n"
             : "\n * with rate feedback: limit * clamp(tanh(...) - gain * obs[index], -1, 1),\n")
     << " * as freefloat's Policy::torques() does (to float rounding). Thread-safe and\n"
     << " * reentrant; uses 2 * " << n.upper << "_MAX_WIDTH floats of stack.\n"
     << " *\n"
     << " * model: " << comment_safe(meta.model_name)
     << ", scenario: " << comment_safe(meta.scenario_name) << "\n"
     << " * policy version " << meta.policy_version << ", training step " << meta.training_step
     << ", env steps " << meta.env_steps << "\n"
     << " * run id: " << comment_safe(meta.run_id)
     << ", config hash: " << comment_safe(meta.config_hash) << "\n"
     << " * observation layout (obs[i]):\n";
  for (std::size_t i = 0; i < meta.observation_names.size(); ++i) {
    os << " *   " << i << " " << comment_safe(meta.observation_names[i]) << "\n";
  }
  os << " * action layout (torques[i], N*m):\n";
  for (std::size_t i = 0; i < meta.action_names.size(); ++i) {
    os << " *   " << i << " " << comment_safe(meta.action_names[i]) << "  (limit "
       << c_float(snapshot.torque_limits(static_cast<Eigen::Index>(i))) << ")\n";
  }
  os << " */\n"
     << "#ifndef " << n.upper << "_H_\n#define " << n.upper << "_H_\n\n#include <math.h>\n\n"
     << "#define " << n.upper << "_OBSERVATION_SIZE " << net.input_size() << "\n"
     << "#define " << n.upper << "_ACTION_SIZE " << net.output_size() << "\n"
     << "#define " << n.upper << "_MAX_WIDTH " << max_width(net) << "\n"
     << "#define " << n.upper << "_DECISION_INTERVAL " << snapshot.decision_interval << "\n\n";
}

// The normaliser, every layer's weights and biases, the torque limits and
// the rate feedback, as static const arrays.
void emit_data(std::ostringstream& os, const PolicySnapshot& snapshot, const Names& n) {
  const NetworkWeights& net = snapshot.network;
  if (snapshot.normalizer.mean.size() > 0) {
    const NormalizerState& norm = snapshot.normalizer;
    emit_array(os, n.prefix + "_norm_mean", n.upper + "_OBSERVATION_SIZE", norm.mean.data(),
               norm.mean.size(), "observation normaliser: mean");
    emit_array(os, n.prefix + "_norm_stddev", n.upper + "_OBSERVATION_SIZE", norm.stddev.data(),
               norm.stddev.size(), "observation normaliser: standard deviation");
    os << "static const float " << n.prefix << "_norm_clip = " << c_float(norm.clip) << ";\n\n";
  }
  for (std::size_t i = 0; i < net.layers.size(); ++i) {
    const DenseLayer& l = net.layers[i];
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> w = l.weight;
    const std::string p = n.prefix + "_layer" + std::to_string(i);
    std::ostringstream dims;
    dims << w.rows() << " * " << w.cols();
    emit_array(
        os, p + "_weight", dims.str(), w.data(), w.size(),
        "layer " + std::to_string(i) + " weight, row-major " + dims.str() + " (outputs x inputs)");
    emit_array(os, p + "_bias", std::to_string(l.bias.size()), l.bias.data(), l.bias.size(),
               "layer " + std::to_string(i) + " bias");
  }
  emit_array(os, n.prefix + "_torque_limits", n.upper + "_ACTION_SIZE",
             snapshot.torque_limits.data(), snapshot.torque_limits.size(), "torque limits, N*m");
  const RateFeedback& feedback = snapshot.rate_feedback;
  if (!feedback.empty()) {
    emit_array(os, n.prefix + "_rate_gain", n.upper + "_ACTION_SIZE", feedback.gain.data(),
               feedback.gain.size(), "rate feedback: gain per action (action units per obs unit)");
    os << "/* rate feedback: the observation element each action's gain multiplies */\n"
       << "static const int " << n.prefix << "_rate_index[" << n.upper << "_ACTION_SIZE] = {";
    for (std::size_t k = 0; k < feedback.observation_index.size(); ++k)
      os << (k ? ", " : "") << feedback.observation_index[k];
    os << "};\n\n";
  }
}

void emit_dense(std::ostringstream& os, const Names& n) {
  os << "/* out = W in + b, W row-major (outputs x inputs). */\n"
     << "static inline void " << n.prefix
     << "_dense(const float* w, const float* b, int outputs, int inputs,\n"
     << "    const float* in, float* out) {\n"
     << "  int r, c;\n"
     << "  for (r = 0; r < outputs; ++r) {\n"
     << "    const float* row = w + (long)r * inputs;\n"
     << "    float acc = b[r];\n"
     << "    for (c = 0; c < inputs; ++c) acc += row[c] * in[c];\n"
     << "    out[r] = acc;\n"
     << "  }\n"
     << "}\n\n";
}

// The layers, ping-ponging between the buffers a and b; returns the one the
// last layer's output lands in.
const char* emit_layers(std::ostringstream& os, const NetworkWeights& net, const Names& n) {
  const char* cur = "a";
  for (std::size_t i = 0; i < net.layers.size(); ++i) {
    const DenseLayer& l = net.layers[i];
    const char* next = cur[0] == 'a' ? "b" : "a";
    const std::string p = n.prefix + "_layer" + std::to_string(i);
    os << "  " << n.prefix << "_dense(" << p << "_weight, " << p << "_bias, " << l.weight.rows()
       << ", " << l.weight.cols() << ", " << cur << ", " << next << ");\n";
    const bool last = i + 1 == net.layers.size();
    if (l.activation == Activation::kRelu) {
      os << "  for (i = 0; i < " << l.weight.rows() << "; ++i) if (" << next << "[i] < 0.0f) "
         << next << "[i] = 0.0f;\n";
    } else if (l.activation == Activation::kTanh && !last) {
      os << "  for (i = 0; i < " << l.weight.rows() << "; ++i) " << next << "[i] = tanhf(" << next
         << "[i]);\n";
    }
    cur = next;
  }
  return cur;
}

// _forward (a decision every step: the torques) or _decide (held
// decisions: the decision alone): finite check, normaliser, layers, output.
void emit_forward(std::ostringstream& os, const PolicySnapshot& snapshot, const Names& n) {
  const int interval = snapshot.decision_interval;
  const RateFeedback& feedback = snapshot.rate_feedback;
  os << (interval == 1
             ? "/* Returns 0, or -1 (torques all 0) if an observation is NaN or infinite. */\n"
             : "/* The network's decision (held for " + std::to_string(interval) +
                   " control steps); returns 0, or -1 (decision all 0) if an\n"
                   " * observation is NaN or infinite. */\n")
     << "static inline int " << n.prefix
     << (interval == 1 ? "_forward(const float* obs, float* torques) {\n"
                       : "_decide(const float* obs, float* decision) {\n")
     << "  float a[" << n.upper << "_MAX_WIDTH];\n"
     << "  float b[" << n.upper << "_MAX_WIDTH];\n"
     << "  int i;\n"
     << "  for (i = 0; i < " << n.upper << "_OBSERVATION_SIZE; ++i) {\n"
     << "    if (!isfinite(obs[i])) {\n"
     << "      for (i = 0; i < " << n.upper << "_ACTION_SIZE; ++i) "
     << (interval == 1 ? "torques" : "decision") << "[i] = 0.0f;\n"
     << "      return -1;\n"
     << "    }\n";
  if (snapshot.normalizer.mean.size() > 0) {
    const std::string& p = n.prefix;
    os << "    a[i] = (obs[i] - " << p << "_norm_mean[i]) / " << p << "_norm_stddev[i];\n"
       << "    if (a[i] < -" << p << "_norm_clip) a[i] = -" << p << "_norm_clip;\n"
       << "    if (a[i] > " << p << "_norm_clip) a[i] = " << p << "_norm_clip;\n";
  } else {
    os << "    a[i] = obs[i];\n";
  }
  os << "  }\n";
  const char* cur = emit_layers(os, snapshot.network, n);
  if (interval == 1 && feedback.empty()) {
    os << "  for (i = 0; i < " << n.upper << "_ACTION_SIZE; ++i) torques[i] = " << n.prefix
       << "_torque_limits[i] * tanhf(" << cur << "[i]);\n";
  } else if (interval == 1) {
    // Every obs read happens before the first torque is written, so a
    // caller may pass one buffer for both, as without feedback.
    os << "  for (i = 0; i < " << n.upper << "_ACTION_SIZE; ++i) {\n"
       << "    float u = tanhf(" << cur << "[i]) - " << n.prefix << "_rate_gain[i] * obs["
       << n.prefix << "_rate_index[i]];\n"
       << "    if (u < -1.0f) u = -1.0f;\n"
       << "    if (u > 1.0f) u = 1.0f;\n"
       << "    " << cur << "[i] = u;\n"
       << "  }\n"
       << "  for (i = 0; i < " << n.upper << "_ACTION_SIZE; ++i) torques[i] = " << n.prefix
       << "_torque_limits[i] * " << cur << "[i];\n";
  } else {
    os << "  for (i = 0; i < " << n.upper << "_ACTION_SIZE; ++i) decision[i] = tanhf(" << cur
       << "[i]);\n";
  }
  os << "  return 0;\n"
     << "}\n\n";
}

// Held decisions only: _control, the torques of one control step from the
// held decision (and the current observation, with rate feedback).
void emit_control(std::ostringstream& os, const PolicySnapshot& snapshot, const Names& n) {
  const bool feedback = !snapshot.rate_feedback.empty();
  os << "/* One control step with the held decision: torques from decision and the\n"
     << " * current obs" << (feedback ? " (rate feedback)" : "") << ". */\n"
     << "static inline void " << n.prefix
     << "_control(const float* obs, const float* decision, float* torques) {\n"
     << "  int i;\n";
  if (!feedback) {
    os << "  (void)obs;\n"
       << "  for (i = 0; i < " << n.upper << "_ACTION_SIZE; ++i) torques[i] = " << n.prefix
       << "_torque_limits[i] * decision[i];\n";
  } else {
    os << "  float u[" << n.upper << "_ACTION_SIZE];\n"
       << "  for (i = 0; i < " << n.upper << "_ACTION_SIZE; ++i) {\n"
       << "    u[i] = decision[i] - " << n.prefix << "_rate_gain[i] * obs[" << n.prefix
       << "_rate_index[i]];\n"
       << "    if (u[i] < -1.0f) u[i] = -1.0f;\n"
       << "    if (u[i] > 1.0f) u[i] = 1.0f;\n"
       << "  }\n"
       << "  for (i = 0; i < " << n.upper << "_ACTION_SIZE; ++i) torques[i] = " << n.prefix
       << "_torque_limits[i] * u[i];\n";
  }
  os << "}\n\n";
}

}  // namespace

std::string export_c_header(const PolicySnapshot& snapshot, const std::string& prefix) {
  const Names names = checked_names(prefix);
  validate_snapshot(snapshot, "snapshot to export");
  std::ostringstream os;
  emit_preamble(os, snapshot, names);
  emit_data(os, snapshot, names);
  emit_dense(os, names);
  emit_forward(os, snapshot, names);
  if (snapshot.decision_interval > 1) emit_control(os, snapshot, names);
  os << "#endif /* " << names.upper << "_H_ */\n";
  return os.str();
}

}  // namespace freefloat::policy
