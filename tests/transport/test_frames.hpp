// Valid messages of every kind, for the transport tests.
#pragma once

#include "freefloat/transport/codec.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace freefloat::transport::testing {

inline Expectations test_expectations() {
  Expectations e;
  e.run_id = "run-7";
  e.config_hash = 0x1234abcd5678ef01ull;
  e.obs_dim = 43;
  e.act_dim = 6;
  e.max_frame_bytes = 1 << 20;
  e.max_transitions = 1024;
  return e;
}

// A valid batch of n transitions with deterministic values.
inline proto::TransitionBatch valid_batch(const Expectations& e, std::uint32_t n,
                                          std::uint32_t actor_id = 3) {
  TransitionBatchBuilder b(make_header(e.run_id, e.config_hash), actor_id, e.obs_dim, e.act_dim, n);
  std::vector<float> obs(e.obs_dim), next(e.obs_dim), act(e.act_dim);
  for (std::uint32_t i = 0; i < n; ++i) {
    for (std::uint32_t k = 0; k < e.obs_dim; ++k) {
      obs[k] = 0.01f * static_cast<float>(i * 100 + k);
      next[k] = obs[k] + 0.5f;
    }
    for (std::uint32_t k = 0; k < e.act_dim; ++k) {
      act[k] = -1.0f + 2.0f * static_cast<float>((i + k) % 7) / 6.0f;
    }
    b.add(obs, act, -0.1f * static_cast<float>(i), next, i + 1 == n, false, 0.99f);
  }
  proto::EpisodeSummary ep;
  ep.set_episode_return(-12.5);
  ep.set_length(400);
  ep.set_min_distance_m(0.05f);
  ep.set_min_orientation_deg(7.0f);
  b.add_episode(ep);
  b.set_policy_version(11);
  std::string bytes;
  b.finish(bytes);
  proto::TransitionBatch out;
  out.ParseFromArray(bytes.data(), static_cast<int>(bytes.size() - kFrameTrailerBytes));
  return out;
}

// Valid weights: obs_dim -> 8 (relu) -> act_dim (tanh), normaliser set.
inline proto::PolicyWeights valid_weights(const Expectations& e, std::uint64_t version = 5) {
  proto::PolicyWeights w;
  *w.mutable_header() = make_header(e.run_id, e.config_hash);
  w.set_version(version);
  proto::PolicySnapshot* p = w.mutable_policy();
  const std::uint32_t dims[3] = {e.obs_dim, 8, e.act_dim};
  for (int l = 0; l < 2; ++l) {
    proto::DenseLayer* layer = p->add_layers();
    layer->set_inputs(dims[l]);
    layer->set_outputs(dims[l + 1]);
    layer->set_activation(l == 0 ? proto::ACTIVATION_RELU : proto::ACTIVATION_TANH);
    for (std::uint32_t k = 0; k < dims[l] * dims[l + 1]; ++k) {
      layer->add_weight(0.001f * static_cast<float>(k % 17));
    }
    for (std::uint32_t k = 0; k < dims[l + 1]; ++k) layer->add_bias(0.0f);
  }
  for (std::uint32_t k = 0; k < e.obs_dim; ++k) {
    p->mutable_normalizer()->add_mean(0.0f);
    p->mutable_normalizer()->add_stddev(1.0f);
  }
  p->mutable_normalizer()->set_clip(5.0f);
  p->set_policy_version(version);
  return w;
}

}  // namespace freefloat::transport::testing
