// The one episode loop behind evaluate() and trace_episode(), so a traced
// episode is exactly the suite's episode.
#pragma once

#include "freefloat/envs/env.hpp"
#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/evaluator/trace.hpp"
#include "freefloat/policy/policy.hpp"

#include <nlohmann/json.hpp>

#include <Eigen/Core>

#include <cstdint>

namespace freefloat::evaluator::detail {

// Runs one deterministic episode from `seed`. With `trace` non-null, appends
// every sample to it (its geometry fields are filled here too).
EpisodeResult run_episode(const policy::Policy& policy, policy::PolicyWorkspace& workspace,
                          envs::Env& env, std::uint64_t seed, Eigen::VectorXf& obs,
                          Eigen::VectorXf& action, EpisodeTrace* trace);

// Throws std::invalid_argument naming both sizes when they differ.
void check_fits(const policy::Policy& policy, const envs::Env& env,
                const envs::ScenarioConfig& scenario);

// The per-episode JSON entry of to_json(summary, true).
nlohmann::json episode_json(const EpisodeResult& r);

}  // namespace freefloat::evaluator::detail
