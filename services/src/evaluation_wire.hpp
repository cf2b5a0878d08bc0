// Private to services: an evaluation on the request channel
// (proto::EvaluationSummary, cluster.proto) and back. The codec
// (transport::decode_request) has validated a received summary.
#pragma once

#include "freefloat/evaluator/evaluate.hpp"
#include "freefloat/proto/cluster.pb.h"

namespace freefloat::services {

void evaluation_to_wire(const evaluator::EvalSummary& eval, proto::EvaluationSummary& out);
evaluator::EvalSummary evaluation_from_wire(const proto::EvaluationSummary& wire);

}  // namespace freefloat::services
