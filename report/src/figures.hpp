// The report's figures as one JSON document, and the HTML page around it.
// Split from report.cpp so each piece is tested alone (tests/report/).
#pragma once

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/evaluator/trace.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace freefloat::report::detail {

// Lines of a JSON-lines file. A missing file gives an empty list and one
// message; a line that is not a JSON object is skipped with a message naming
// file:line (never silently).
std::vector<nlohmann::json> read_jsonl(const std::string& path, bool required_note,
                                       std::vector<std::string>& messages);

// The training section from RUN_DIR/episodes.jsonl and RUN_DIR/metrics.jsonl:
// {"episodes": {env_steps, return, success, capture_avoid, length, actor},
//  "window", "return_moving_average", "success_rate_moving",
//  "progress": {env_steps, train_success_rate, train_return_mean},
//  "evaluations": {version, env_steps, success_rate, capture_avoid_rate,
//                  min_d_mean, min_theta_deg_mean}}.
// Entries of episodes.jsonl with a missing or mistyped required key
// (env_steps >= 0, return finite, success bool) are skipped with a message.
nlohmann::json training_section(const std::string& run_dir, int window,
                                std::vector<std::string>& messages);

// Success by region: every episode's start target with its outcome, and a
// 3 x 3 grid over the x-z range of the targets with the success count per
// cell ("fixed_target": true when every episode had the same target).
nlohmann::json regions_section(const evaluator::EvalSummary& summary);

// Base disturbance of a trace (Fig. 5.27): position (m) and attitude
// (roll, pitch, yaw and the total rotation angle, degrees) relative to the
// base's pose at reset.
nlohmann::json base_disturbance(const evaluator::EpisodeTrace& trace);

// The whole page: figures JSON inlined (with "</" escaped), the libraries and
// report.js/css inlined. No external reference of any kind.
std::string render_html(const nlohmann::json& figures, const std::string& title);

}  // namespace freefloat::report::detail
