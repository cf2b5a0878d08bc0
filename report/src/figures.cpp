#include "figures.hpp"

#include "embedded_assets.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <stdexcept>

namespace freefloat::report::detail {

namespace fs = std::filesystem;

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

bool is_finite_number(const nlohmann::json& v) {
  return v.is_number() && std::isfinite(v.get<double>());
}

std::string where(const std::string& path, int line) { return path + ":" + std::to_string(line); }

}  // namespace

std::vector<nlohmann::json> read_jsonl(const std::string& path, bool required_note,
                                       std::vector<std::string>& messages) {
  std::vector<nlohmann::json> out;
  std::ifstream in(path);
  if (!in) {
    if (required_note) messages.push_back(path + " not found");
    return out;
  }
  std::string line;
  int number = 0;
  int bad = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object()) {
      // A line being appended while we read is torn; name the first few.
      if (++bad <= 5) messages.push_back(where(path, number) + ": not a JSON object, skipped");
      continue;
    }
    j["_line"] = number;
    out.push_back(std::move(j));
  }
  if (bad > 5) {
    messages.push_back(path + ": " + std::to_string(bad - 5) + " more malformed lines skipped");
  }
  return out;
}

nlohmann::json training_section(const std::string& run_dir, int window,
                                std::vector<std::string>& messages) {
  const fs::path root(run_dir);
  nlohmann::json section;
  section["window"] = window;

  // Per-episode curve (Fig. 5.16).
  const std::string episodes_path = (root / "episodes.jsonl").string();
  struct Row {
    double env_steps, ret;
    bool success, capture_avoid;
    double length, actor;
  };
  std::vector<Row> rows;
  std::vector<std::string> episode_messages;
  const auto lines = read_jsonl(episodes_path, false, episode_messages);
  if (!fs::exists(episodes_path)) {
    messages.push_back(episodes_path +
                       " not found: no per-episode training curve (the learner writes one line "
                       "per actor episode); the progress lines of metrics.jsonl are shown instead");
  }
  int bad = 0;
  for (const auto& j : lines) {
    const int line = j["_line"].get<int>();
    std::string problem;
    if (!j.contains("env_steps") || !j["env_steps"].is_number() ||
        j["env_steps"].get<double>() < 0) {
      problem = "\"env_steps\" missing or not a number >= 0";
    } else if (!j.contains("return") || !is_finite_number(j["return"])) {
      problem = "\"return\" missing or not a finite number";
    } else if (!j.contains("success") || !j["success"].is_boolean()) {
      problem = "\"success\" missing or not true/false";
    }
    if (!problem.empty()) {
      if (++bad <= 5) episode_messages.push_back(where(episodes_path, line) + ": " + problem);
      continue;
    }
    Row r{};
    r.env_steps = j["env_steps"].get<double>();
    r.ret = j["return"].get<double>();
    r.success = j["success"].get<bool>();
    r.capture_avoid = j.value("capture_avoid", r.success);
    r.length = j.contains("length") && j["length"].is_number() ? j["length"].get<double>() : 0.0;
    r.actor = j.contains("actor") && j["actor"].is_number() ? j["actor"].get<double>() : 0.0;
    rows.push_back(r);
  }
  if (bad > 5) {
    episode_messages.push_back(episodes_path + ": " + std::to_string(bad - 5) +
                               " more lines with missing keys skipped");
  }
  messages.insert(messages.end(), episode_messages.begin(), episode_messages.end());
  // Actors finish episodes out of order; the curve is over collected experience.
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.env_steps < b.env_steps; });
  nlohmann::json ep = {
      {"env_steps", nlohmann::json::array()}, {"return", nlohmann::json::array()},
      {"success", nlohmann::json::array()},   {"capture_avoid", nlohmann::json::array()},
      {"length", nlohmann::json::array()},    {"actor", nlohmann::json::array()}};
  nlohmann::json ma = nlohmann::json::array();
  nlohmann::json sr = nlohmann::json::array();
  double sum = 0.0;
  int successes = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    ep["env_steps"].push_back(r.env_steps);
    ep["return"].push_back(r.ret);
    ep["success"].push_back(r.success);
    ep["capture_avoid"].push_back(r.capture_avoid);
    ep["length"].push_back(r.length);
    ep["actor"].push_back(r.actor);
    sum += r.ret;
    successes += r.success ? 1 : 0;
    if (i >= static_cast<std::size_t>(window)) {
      sum -= rows[i - static_cast<std::size_t>(window)].ret;
      successes -= rows[i - static_cast<std::size_t>(window)].success ? 1 : 0;
    }
    const double n = static_cast<double>(std::min(i + 1, static_cast<std::size_t>(window)));
    ma.push_back(sum / n);
    sr.push_back(successes / n);
  }
  section["episodes"] = std::move(ep);
  section["return_moving_average"] = std::move(ma);
  section["success_rate_moving"] = std::move(sr);

  // Learner progress and evaluations (metrics.jsonl).
  const std::string metrics_path = (root / "metrics.jsonl").string();
  const auto metrics = read_jsonl(metrics_path, true, messages);
  nlohmann::json progress = {{"env_steps", nlohmann::json::array()},
                             {"train_success_rate", nlohmann::json::array()},
                             {"train_return_mean", nlohmann::json::array()}};
  nlohmann::json evals = {
      {"version", nlohmann::json::array()},      {"env_steps", nlohmann::json::array()},
      {"success_rate", nlohmann::json::array()}, {"capture_avoid_rate", nlohmann::json::array()},
      {"min_d_mean", nlohmann::json::array()},   {"min_theta_deg_mean", nlohmann::json::array()}};
  for (const auto& j : metrics) {
    const std::string event = j.value("event", std::string());
    if (event == "progress" && j.contains("env_steps") && j["env_steps"].is_number()) {
      progress["env_steps"].push_back(j["env_steps"]);
      progress["train_success_rate"].push_back(
          is_finite_number(j.value("train_success_rate", nlohmann::json()))
              ? j["train_success_rate"]
              : nlohmann::json());
      progress["train_return_mean"].push_back(
          is_finite_number(j.value("train_return_mean", nlohmann::json())) ? j["train_return_mean"]
                                                                           : nlohmann::json());
    } else if (event.empty() &&
               is_finite_number(j.value("freefloat_learner_env_steps_total", nlohmann::json()))) {
      // The learner's metrics series (both the cluster and the single-process
      // trainer write them): no mean return there, the success ratio is.
      progress["env_steps"].push_back(j["freefloat_learner_env_steps_total"]);
      const nlohmann::json success =
          j.value("freefloat_learner_train_success_ratio", nlohmann::json());
      progress["train_success_rate"].push_back(is_finite_number(success) ? success
                                                                         : nlohmann::json());
      progress["train_return_mean"].push_back(nlohmann::json());
    } else if (event == "evaluation") {
      const auto& e = j.value("eval", nlohmann::json::object());
      if (!j.contains("env_steps") || !j["env_steps"].is_number() || !e.is_object() ||
          !is_finite_number(e.value("success_rate", nlohmann::json()))) {
        messages.push_back(where(metrics_path, j["_line"].get<int>()) +
                           ": evaluation line without env_steps or eval.success_rate, skipped");
        continue;
      }
      evals["version"].push_back(j.value("policy_version", 0));
      evals["env_steps"].push_back(j["env_steps"]);
      evals["success_rate"].push_back(e["success_rate"]);
      evals["capture_avoid_rate"].push_back(e.value("capture_avoid_rate", 0.0));
      evals["min_d_mean"].push_back(e.value("min_d_mean", 0.0));
      evals["min_theta_deg_mean"].push_back(e.value("min_theta_deg_mean", 0.0));
      evals["diverged_episodes"].push_back(e.value("diverged_episodes", 0));
    }
  }
  section["progress"] = std::move(progress);
  section["evaluations"] = std::move(evals);
  return section;
}

nlohmann::json regions_section(const evaluator::EvalSummary& summary) {
  nlohmann::json points = nlohmann::json::array();
  double lo[3] = {INFINITY, INFINITY, INFINITY};
  double hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (const auto& r : summary.results) {
    points.push_back({{"x", r.target_position.x()},
                      {"y", r.target_position.y()},
                      {"z", r.target_position.z()},
                      {"success", r.success},
                      {"capture_avoid", r.capture_avoid},
                      {"final_d", r.final_d}});
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], r.target_position[c]);
      hi[c] = std::max(hi[c], r.target_position[c]);
    }
  }
  nlohmann::json out;
  out["points"] = points;
  const bool fixed = summary.results.empty() ||
                     (hi[0] - lo[0] < 1e-9 && hi[1] - lo[1] < 1e-9 && hi[2] - lo[2] < 1e-9);
  out["fixed_target"] = fixed;
  nlohmann::json cells = nlohmann::json::array();
  if (!fixed) {
    constexpr int kBins = 3;
    const auto bin = [&](double v, int c) {
      const double span = hi[c] - lo[c];
      if (span < 1e-12) return 0;
      return std::min(kBins - 1, static_cast<int>((v - lo[c]) / span * kBins));
    };
    int episodes[kBins][kBins] = {};
    int successes[kBins][kBins] = {};
    for (const auto& r : summary.results) {
      const int bx = bin(r.target_position.x(), 0);
      const int bz = bin(r.target_position.z(), 2);
      ++episodes[bx][bz];
      successes[bx][bz] += r.success ? 1 : 0;
    }
    for (int bx = 0; bx < kBins; ++bx) {
      for (int bz = 0; bz < kBins; ++bz) {
        const double xs = (hi[0] - lo[0]) / kBins;
        const double zs = (hi[2] - lo[2]) / kBins;
        cells.push_back({{"x_lo", lo[0] + bx * xs},
                         {"x_hi", lo[0] + (bx + 1) * xs},
                         {"z_lo", lo[2] + bz * zs},
                         {"z_hi", lo[2] + (bz + 1) * zs},
                         {"episodes", episodes[bx][bz]},
                         {"successes", successes[bx][bz]}});
      }
    }
  }
  out["cells"] = std::move(cells);
  return out;
}

nlohmann::json base_disturbance(const evaluator::EpisodeTrace& trace) {
  nlohmann::json pos = {nlohmann::json::array(), nlohmann::json::array(), nlohmann::json::array()};
  nlohmann::json rpy = {nlohmann::json::array(), nlohmann::json::array(), nlohmann::json::array()};
  nlohmann::json angle = nlohmann::json::array();
  if (trace.base.empty()) return {{"position", pos}, {"attitude_deg", rpy}, {"angle_deg", angle}};
  const Eigen::Vector3d p0 = trace.base.front().position;
  const Eigen::Quaterniond q0 = trace.base.front().orientation.normalized();
  for (const auto& pose : trace.base) {
    const Eigen::Vector3d dp = pose.position - p0;
    for (int c = 0; c < 3; ++c) pos[static_cast<std::size_t>(c)].push_back(dp[c]);
    // Attitude change in the initial base frame; roll-pitch-yaw as Rz·Ry·Rx.
    const Eigen::Quaterniond dq = q0.conjugate() * pose.orientation.normalized();
    const Eigen::Matrix3d m = dq.toRotationMatrix();
    const double pitch = std::asin(std::clamp(-m(2, 0), -1.0, 1.0));
    const double roll = std::atan2(m(2, 1), m(2, 2));
    const double yaw = std::atan2(m(1, 0), m(0, 0));
    rpy[0].push_back(roll * kRadToDeg);
    rpy[1].push_back(pitch * kRadToDeg);
    rpy[2].push_back(yaw * kRadToDeg);
    angle.push_back(2.0 * std::acos(std::clamp(std::abs(dq.w()), 0.0, 1.0)) * kRadToDeg);
  }
  return {{"position", pos}, {"attitude_deg", rpy}, {"angle_deg", angle}};
}

namespace {

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Inside <script>, "</script" or "<!--" would change how the page parses. In
// JSON a '<' can only sit inside a string, where \u003c is the same character.
std::string json_script_safe(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

// The libraries are inlined verbatim; none of the packaged builds contains the
// sequences, and a future one that does must not silently break the page.
const std::string& script_checked(const std::string& code, const char* name) {
  if (code.find("</script") != std::string::npos || code.find("<!--") != std::string::npos) {
    throw std::logic_error(std::string(name) +
                           " contains '</script' or '<!--' and cannot be inlined as is");
  }
  return code;
}

}  // namespace

std::string render_html(const nlohmann::json& figures, const std::string& title) {
  std::string page;
  page += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  page += "<meta name=\"generator\" content=\"freefloat report (docs/reports.md)\">\n";
  page += "<title>" + html_escape(title) + "</title>\n<style>\n" + report_css() + "\n</style>\n";
  // Errors anywhere (library or report code) end up in the status line, which
  // the browser test reads.
  page +=
      "<script>window.__reportErrors=[];window.onerror=function(m,s,l,c,e){"
      "window.__reportErrors.push(String(m)+' (line '+l+')');"
      "var el=document.getElementById('report-status');"
      "if(el){el.textContent='error: '+window.__reportErrors.join('; ');"
      "el.setAttribute('data-status','error');}};</script>\n";
  page += "</head>\n<body>\n";
  page += "<header><h1>" + html_escape(title) +
          "</h1><p id=\"report-status\" data-status=\"pending\">rendering...</p></header>\n";
  page += "<main id=\"report\"></main>\n";
  page += "<script type=\"application/json\" id=\"report-data\">" +
          json_script_safe(figures.dump()) + "</script>\n";
  page += "<script>\n" + script_checked(chart_js(), "Chart.js") + "\n</script>\n";
  page += "<script>\n" + script_checked(three_js(), "three.js") + "\n</script>\n";
  page += "<script>\n" + script_checked(report_js(), "report.js") + "\n</script>\n";
  page += "</body>\n</html>\n";
  return page;
}

}  // namespace freefloat::report::detail
