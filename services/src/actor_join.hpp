// The actor's join handshake with the learner (docs/protocol.md "Join").
// Two steps: a discovery join (dims and hash 0: "tell me the run") returns
// the run's config; the actor resolves it, checks that its own hash of it
// matches the learner's, builds its environments, and then joins for real
// with its dims and hash, which the learner checks strictly
// (transport::decode_request). Both steps retry with back-off until the
// learner answers or the stop flag is set.
#pragma once

#include "freefloat/proto/cluster.pb.h"
#include "freefloat/services/actor_service.hpp"
#include "freefloat/training/train_config.hpp"
#include "freefloat/transport/codec.hpp"
#include "freefloat/transport/endpoints.hpp"

#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>

namespace freefloat::services::detail {

// What the discovery join tells an actor: the run's config, resolved for
// this actor (its seed, its share of the random warm-up, one thread).
struct DiscoveredRun {
  training::TrainConfig config;
  std::int64_t warmup_left = 0;  // the run's random warm-up env steps not yet done
};

class LearnerJoin {
 public:
  LearnerJoin(const ActorServiceOptions& options, transport::Context& context, std::ostream& log);
  // Step 1; nullopt if stopped first. Throws std::runtime_error for a
  // refused join or a config that hashes differently here.
  std::optional<DiscoveredRun> discover();
  // Step 2 with the collector's sizes; nullopt if stopped first.
  std::optional<proto::JoinReply> join(std::uint32_t obs_dim, std::uint32_t act_dim);
  // What the joined run's frames must carry (valid after join()).
  const transport::Expectations& expectations() const { return want_; }

 private:
  bool ask(const transport::Expectations& want, bool discovery);

  const ActorServiceOptions& o_;
  std::ostream& log_;
  transport::RequestClient req_;
  proto::Request request_;
  proto::Reply reply_;
  transport::Expectations want_;
  std::chrono::milliseconds backoff_{100};
  bool warned_ = false;
  std::string frame_;
};

}  // namespace freefloat::services::detail
