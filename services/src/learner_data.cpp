// The learner service's data path: transitions in from the actors (ingest,
// with each actor's sequence and the ingest window's acks) and the weights
// out to them (the broadcast).
#include "learner_service_impl.hpp"

namespace freefloat::services::detail {

void LearnerService::publish(const policy::PolicySnapshot& snapshot, std::uint64_t version) {
  *weights_msg_.mutable_header() = transport::make_header(loop_.run_id(), hash_);
  weights_msg_.set_version(version);
  weights_msg_.set_learner_instance(instance_);
  *weights_msg_.mutable_policy() = to_wire(snapshot);
  broadcast_weights();
}

void LearnerService::broadcast_weights() {
  weights_msg_.clear_ingested();
  for (const auto& [id, a] : actors_) {
    proto::IngestAck* ack = weights_msg_.add_ingested();
    ack->set_actor_id(id);
    ack->set_next_sequence(a.next_sequence);
  }
  transport::encode(weights_msg_, weights_frame_);
  broadcast_.publish(weights_frame_);
  acks_changed_ = false;
  last_broadcast_ = Clock::now();
}

// Only while the rate limiter takes data: a learner that is behind leaves
// frames in the (bounded) socket queues and the actors' own queues absorb
// (and count) the excess.
int LearnerService::ingest_round() {
  int read = 0;
  for (; read < 64 && loop_.can_insert(); ++read) {
    const auto frame = ingest_.receive(std::chrono::milliseconds(0));
    if (!frame) break;
    m_frames_.inc();
    const transport::Status s = decoder_.decode(*frame);
    if (!s) {
      m_rejected_[static_cast<std::size_t>(s.reason())]->inc();
      if (rejects_.record(s.reason())) {
        log_ << "[learner] refused an ingest frame (" << transport::reason_label(s.reason())
             << "): " << s.detail() << " (further ones of this kind are only counted)\n"
             << std::flush;
      }
      continue;
    }
    accept_batch();
  }
  return read;
}

void LearnerService::accept_batch() {
  const proto::TransitionBatch& b = decoder_.batch();
  loop_.note_acting_version(b.policy_version());
  const auto n = static_cast<Eigen::Index>(decoder_.size());
  loop_.observe(Eigen::Map<const Eigen::MatrixXf>(b.obs().data(), env_.observation_size(), n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    loop_.insert(decoder_.obs(k).data(), decoder_.action(k).data(), decoder_.reward(k),
                 decoder_.next_obs(k).data(), decoder_.discount(k));
  }
  loop_.add_env_steps(static_cast<std::int64_t>(b.env_steps()));
  std::int64_t diverged = 0;
  for (const auto& e : b.episodes()) {
    diverged += e.diverged() ? 1 : 0;
    loop_.episode_end({.actor = b.actor_id(),
                       .episode_return = e.episode_return(),
                       .length = static_cast<int>(e.length()),
                       .success = e.success(),
                       .capture_avoid = e.capture_avoid(),
                       .min_d = e.min_distance_m(),
                       .min_theta_deg = e.min_orientation_deg(),
                       .diverged = e.diverged()});
  }
  if (b.episodes_size() > 0) loop_.flush_episodes();
  ActorState& a = actor_state(b);
  a.last_seen = Clock::now();
  a.transitions += static_cast<std::uint64_t>(n);
  a.last_seen_gauge->set(
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
  a.transitions_counter->inc(static_cast<double>(n));
  a.diverged_counter->inc(static_cast<double>(diverged));
  acks_changed_ = true;
}

// The sender's entry (created with its metric series on its first batch),
// with its sequence gap counted.
ActorState& LearnerService::actor_state(const proto::TransitionBatch& b) {
  auto [it, fresh] = actors_.try_emplace(b.actor_id());
  ActorState& a = it->second;
  if (fresh) {
    const metrics::Labels labels{{"actor", std::to_string(b.actor_id())}};
    a.last_seen_gauge = &m_.gauge("freefloat_learner_actor_last_seen_timestamp_seconds",
                                  "Unix time of the last accepted batch from each actor.", labels);
    a.transitions_counter = &m_.counter("freefloat_learner_actor_transitions_total",
                                        "Transitions accepted from each actor.", labels);
    a.diverged_counter =
        &m_.counter("freefloat_learner_actor_episodes_diverged_total",
                    "Episodes each actor's envs cut short because the physics ran away.", labels);
    log_ << "[learner] actor " << b.actor_id() << " is sending (sequence " << b.sequence() << ")\n"
         << std::flush;
  } else if (b.sequence() > a.next_sequence) {
    a.batches_lost += b.sequence() - a.next_sequence;
    m_lost_.inc(static_cast<double>(b.sequence() - a.next_sequence));
  }
  // A restarted actor starts again at 0: not a gap.
  a.next_sequence = b.sequence() + 1;
  return a;
}

}  // namespace freefloat::services::detail
