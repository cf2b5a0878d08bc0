#include "actor_join.hpp"

#include "freefloat/common/random.hpp"
#include "freefloat/services/cluster.hpp"

#include <unistd.h>

#include <algorithm>
#include <iostream>
#include <stdexcept>
#include <thread>

namespace freefloat::services::detail {

LearnerJoin::LearnerJoin(const ActorServiceOptions& options, transport::Context& context,
                         std::ostream& log)
    : o_(options),
      log_(log),
      req_(context, options.learner.requests,
           {.timeout = std::chrono::milliseconds(1000), .attempts = 1, .socket = options.socket}) {
  *request_.mutable_header() = transport::make_header("", 0);
  request_.mutable_join()->set_actor_id(o_.actor_id);
  request_.mutable_join()->set_pid(static_cast<std::uint32_t>(::getpid()));
}

// Sends the join until answered; the reply is validated against `want` (with
// discovery, a kConfigHash refusal still carries the run's config).
bool LearnerJoin::ask(const transport::Expectations& want, bool discovery) {
  while (true) {
    if (o_.stop && o_.stop->load()) return false;
    transport::encode(request_, frame_);
    const auto answer = req_.request(frame_);
    if (!answer) {
      if (!warned_)
        log_ << "[actor " << o_.actor_id << "] learner at " << o_.learner.requests
             << " does not answer; retrying with back-off"
             << (o_.socket.curve_client ? " (with CURVE: is this actor's public key on the "
                                          "learner's --curve-authorized list?)"
                                        : "")
             << "\n"
             << std::flush;
      warned_ = true;
      std::this_thread::sleep_for(backoff_);
      backoff_ = std::min(backoff_ * 2, std::chrono::milliseconds(2000));
      continue;
    }
    const transport::Status s = transport::decode_reply(*answer, want, reply_);
    const bool parsed_enough = discovery && !s &&
                               (s.reason() == transport::RejectReason::kConfigHash) &&
                               reply_.has_join();
    if (!s && !parsed_enough && !reply_.has_error())
      throw std::runtime_error("learner's join reply is invalid: " + s.detail());
    if (reply_.has_error()) {
      throw std::runtime_error("learner refused the join of actor " + std::to_string(o_.actor_id) +
                               ": " + reply_.error().message());
    }
    if (!reply_.has_join())
      throw std::runtime_error("learner answered the join with something other than a JoinReply");
    return true;
  }
}

std::optional<DiscoveredRun> LearnerJoin::discover() {
  if (!ask(transport::Expectations{}, true)) return std::nullopt;
  DiscoveredRun run;
  run.config =
      training::parse_train_config(reply_.join().config_yaml(), "the learner's join reply");
  if (wire_config_hash(run.config) != reply_.join().config_hash()) {
    throw std::runtime_error(
        "the learner's config hashes differently here (" + training::config_hash(run.config) +
        "): the actor and learner binaries differ; run the same freefloat build");
  }
  actors::CollectorOptions& c = run.config.collector;
  c.seed = common::derive_seed(reply_.join().run_seed(), o_.actor_id);
  if (o_.envs > 0) c.envs = o_.envs;
  // random_steps is the run's total warm-up: each of K actors does its share
  // of what is left (a resumed run, or a late joiner, has done some of it).
  const std::int64_t run_steps = static_cast<std::int64_t>(
      std::min<std::uint64_t>(reply_.join().env_steps(), std::uint64_t{1} << 62));
  run.warmup_left = std::max<std::int64_t>(0, c.random_steps - run_steps);
  c.random_steps = (run.warmup_left + o_.fleet_size - 1) / o_.fleet_size;
  c.threads = 1;
  want_ = transport::Expectations{};
  want_.run_id = reply_.join().run_id();
  want_.config_hash = reply_.join().config_hash();
  return run;
}

std::optional<proto::JoinReply> LearnerJoin::join(std::uint32_t obs_dim, std::uint32_t act_dim) {
  want_.obs_dim = obs_dim;
  want_.act_dim = act_dim;
  request_.mutable_join()->set_obs_dim(obs_dim);
  request_.mutable_join()->set_act_dim(act_dim);
  request_.mutable_join()->set_config_hash(want_.config_hash);
  *request_.mutable_header() = transport::make_header(want_.run_id, want_.config_hash);
  if (!ask(want_, false)) return std::nullopt;
  return reply_.join();
}

}  // namespace freefloat::services::detail
