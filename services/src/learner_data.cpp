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
  count_ingest_connections();
  return read;
}

void LearnerService::count_ingest_connections() {
  const transport::ConnectionCounts now = ingest_.connections();
  m_ingest_accepted_.inc(static_cast<double>(now.accepted - ingest_connections_seen_.accepted));
  m_ingest_closed_.inc(static_cast<double>(now.closed - ingest_connections_seen_.closed));
  ingest_connections_seen_ = now;
}

void LearnerService::accept_batch() {
  const proto::TransitionBatch& b = decoder_.batch();
  ActorState* const a = admit(b);
  if (!a) return;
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
  a->last_seen = Clock::now();
  a->transitions += static_cast<std::uint64_t>(n);
  a->last_seen_gauge->set(
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
  a->transitions_counter->inc(static_cast<double>(n));
  a->diverged_counter->inc(static_cast<double>(diverged));
  acks_changed_ = true;
}

namespace {

metrics::Labels actor_labels(std::uint32_t id) { return {{"actor", std::to_string(id)}}; }

constexpr const char* kActorSeries[] = {"freefloat_learner_actor_last_seen_timestamp_seconds",
                                        "freefloat_learner_actor_transitions_total",
                                        "freefloat_learner_actor_episodes_diverged_total"};

}  // namespace

// The sender's entry (created with its metric series on its first batch),
// with its sequence gap counted; null when there is no room for a new id.
ActorState* LearnerService::admit(const proto::TransitionBatch& b) {
  const bool known = actors_.contains(b.actor_id());
  if (!known && static_cast<int>(actors_.size()) >= o_.max_actors && !make_room(b.actor_id())) {
    m_actors_refused_.inc();
    if (std::int64_t skipped = 0; refused_actor_lines_.allow(skipped)) {
      log_ << "[learner] refused a batch from actor " << b.actor_id() << ": " << o_.max_actors
           << " actor ids are known and each sent data in the last " << o_.forget_actor_after_s
           << " s (--max-actors)";
      if (skipped > 0) log_ << "; " << skipped << " more such lines held back";
      log_ << "\n" << std::flush;
    }
    return nullptr;
  }
  auto [it, fresh] = actors_.try_emplace(b.actor_id());
  ActorState& a = it->second;
  if (fresh) {
    const metrics::Labels labels = actor_labels(b.actor_id());
    a.last_seen_gauge =
        &m_.gauge(kActorSeries[0], "Unix time of the last accepted batch from each actor.", labels);
    a.transitions_counter =
        &m_.counter(kActorSeries[1], "Transitions accepted from each actor.", labels);
    a.diverged_counter =
        &m_.counter(kActorSeries[2],
                    "Episodes each actor's envs cut short because the physics ran away.", labels);
    log_ << "[learner] actor " << b.actor_id() << " is sending (sequence " << b.sequence() << ")\n"
         << std::flush;
  } else if (b.sequence() > a.next_sequence) {
    a.batches_lost += b.sequence() - a.next_sequence;
    m_lost_.inc(static_cast<double>(b.sequence() - a.next_sequence));
  }
  // A restarted actor starts again at 0: not a gap.
  a.next_sequence = b.sequence() + 1;
  return &a;
}

// Forgets the actor silent longest if it has been silent forget_actor_after_s.
bool LearnerService::make_room(std::uint32_t newcomer) {
  auto stalest = actors_.begin();
  for (auto it = actors_.begin(); it != actors_.end(); ++it)
    if (it->second.last_seen < stalest->second.last_seen) stalest = it;
  if (stalest == actors_.end() ||
      seconds_since(stalest->second.last_seen) < o_.forget_actor_after_s)
    return false;
  if (std::int64_t skipped = 0; forgotten_actor_lines_.allow(skipped)) {
    log_ << "[learner] forgot actor " << stalest->first << " (silent "
         << static_cast<int>(seconds_since(stalest->second.last_seen)) << " s) to admit actor "
         << newcomer << " (--max-actors " << o_.max_actors << ")";
    if (skipped > 0) log_ << "; " << skipped << " more such lines held back";
    log_ << "\n" << std::flush;
  }
  forget(stalest);
  return true;
}

void LearnerService::forget(std::map<std::uint32_t, ActorState>::iterator actor) {
  const metrics::Labels labels = actor_labels(actor->first);
  for (const char* series : kActorSeries) m_.remove(series, labels);
  actors_.erase(actor);
  m_actors_forgotten_.inc();
}

}  // namespace freefloat::services::detail
