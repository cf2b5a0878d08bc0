// Export of a snapshot for use outside freefloat (docs/policy.md, "Export").
// Both exports compute the same thing as Policy::torques(): normaliser,
// MLP, tanh, torque scaling, all inside the exported artefact.
//
//   ONNX (opset 13): input "obs" [batch, obs_dim] float, output "torques"
//   [batch, act_dim]. Nodes: Sub(mean), Div(stddev), the clamp to
//   [-clip, clip] as Relu(z + c) - Relu(z - c) - c (Add/Relu/Sub; OpenCV 4.6
//   cannot read the opset-13 Clip), then per layer Gemm(transB = 1) +
//   Relu/Tanh, [rate feedback: MatMul(obs, gain selection), Sub, the same
//   clamp to [-1, 1]], then Mul(torque limits). Without a normaliser the
//   graph starts at the first Gemm.
//
//   C (C99 header, no dependencies beyond <math.h>): weights as
//   `static const float` arrays and
//     static inline int <prefix>_forward(const float* obs, float* torques);
//   which uses two stack buffers of the widest layer and allocates nothing.
//   A policy with a decision interval K > 1 (Controller, policy.hpp) gets
//   <prefix>_decide(obs, decision), called every K control steps, and
//   <prefix>_control(obs, decision, torques), called every step, instead;
//   <PREFIX>_DECISION_INTERVAL is K. The ONNX export refuses such a policy
//   (a stateless graph cannot hold the decision).
#pragma once

#include "freefloat/policy/snapshot.hpp"

#include <string>

namespace freefloat::policy {

// A serialised ONNX ModelProto. Validates the snapshot first; throws
// std::invalid_argument for a decision interval above 1.
std::string export_onnx(const PolicySnapshot& snapshot);

// Header text. `prefix` names the macros, arrays and function; it must be a
// C identifier (letters, digits, '_', not starting with a digit), else
// std::invalid_argument.
std::string export_c_header(const PolicySnapshot& snapshot, const std::string& prefix = "ffpolicy");

}  // namespace freefloat::policy
