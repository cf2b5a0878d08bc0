// Consistency checks shared by Policy (throws std::invalid_argument) and
// snapshots (throws SnapshotError): each returns an empty string when the
// parts are fine, else a message saying what is wrong and what is allowed.
#pragma once

#include "freefloat/policy/network.hpp"

#include <Eigen/Core>

#include <string>

namespace freefloat::policy::detail {

std::string check_policy_parts(const NetworkWeights& network, const NormalizerState& normalizer,
                               const Eigen::VectorXf& torque_limits,
                               const RateFeedback& rate_feedback = {});

// Control steps per decision in [1, kMaxDecisionInterval].
std::string check_decision_interval(int decision_interval);

const char* activation_name(Activation activation);

}  // namespace freefloat::policy::detail
