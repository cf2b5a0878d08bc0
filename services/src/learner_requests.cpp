// The learner service's request socket: joins, status, snapshot pulls and
// the evaluator's reports.
#include "learner_service_impl.hpp"

namespace freefloat::services::detail {

void LearnerService::handle(std::string_view frame, std::string& out) {
  reply_.Clear();
  *reply_.mutable_header() = transport::make_header(loop_.run_id(), hash_);
  const transport::Status s = transport::decode_request(frame, want_, request_);
  // A discovery join (dims and hash 0) asks for the run's config; it has
  // passed checksum, parsing and header checks. The actor then joins again
  // with its dims and hash, checked strictly.
  const bool discovery = !s && s.reason() == RejectReason::kShape && request_.has_join() &&
                         request_.join().obs_dim() == 0 && request_.join().act_dim() == 0 &&
                         request_.join().config_hash() == 0;
  if (!s && !discovery) {
    auto* e = reply_.mutable_error();
    e->set_code(s.reason() == RejectReason::kConfigHash || s.reason() == RejectReason::kShape
                    ? proto::ERROR_CONFIG_MISMATCH
                : s.reason() == RejectReason::kRunId ? proto::ERROR_WRONG_RUN
                                                     : proto::ERROR_BAD_REQUEST);
    e->set_message("learner refused the request (" +
                   std::string(transport::reason_label(s.reason())) + "): " + s.detail());
  } else if (request_.has_join()) {
    answer_join(request_.join(), discovery);
  } else if (request_.has_status()) {
    answer_status();
  } else if (request_.has_snapshot() && request_.snapshot().best()) {
    answer_best_snapshot(request_.snapshot(), o_.run_dir, reply_);
  } else if (request_.has_snapshot()) {
    answer_snapshot(request_.snapshot());
  } else if (request_.has_evaluation()) {
    answer_evaluation(request_.evaluation());
  }
  transport::encode(reply_, out);
}

void LearnerService::answer_join(const proto::JoinRequest& join, bool discovery) {
  const training::LearnerLoopCounters k = loop_.counters();
  auto* j = reply_.mutable_join();
  *j->mutable_weights() = weights_msg_;
  j->set_run_id(loop_.run_id());
  j->set_config_yaml(config_yaml_);
  j->set_config_hash(hash_);
  j->set_run_seed(config_.seed);
  j->set_env_steps(static_cast<std::uint64_t>(k.env_steps));
  if (discovery) {
    if (join.evaluator() && !evaluator_attached_) {
      evaluator_attached_ = true;
      log_ << "[learner] an evaluator is attached (pid " << join.pid() << ")\n" << std::flush;
    }
    return;
  }
  m_joins_.inc();
  std::int64_t not_logged = 0;
  if (!join_lines_.allow(not_logged)) return;
  log_ << "[learner] actor " << join.actor_id() << " joined (pid " << join.pid()
       << "), weights version " << k.weights_version;
  if (not_logged > 0) {
    log_ << " (" << not_logged << " earlier joins not logged, "
         << "freefloat_learner_joins_total counts them all)";
  }
  log_ << "\n" << std::flush;
}

void LearnerService::answer_status() {
  const training::LearnerLoopCounters k = loop_.counters();
  auto* st = reply_.mutable_status();
  st->set_env_steps(static_cast<std::uint64_t>(k.env_steps));
  st->set_transitions_received(static_cast<std::uint64_t>(k.transitions));
  st->set_transitions_rejected(rejects_.total());
  st->set_updates(static_cast<std::uint64_t>(k.updates));
  st->set_episodes(static_cast<std::uint64_t>(k.episodes));
  st->set_episodes_diverged(static_cast<std::uint64_t>(k.episodes_diverged));
  st->set_replay_size(static_cast<std::uint64_t>(loop_.replay().size()));
  st->set_replay_capacity(static_cast<std::uint64_t>(loop_.replay().capacity()));
  st->set_weights_version(k.weights_version);
  st->set_latest_snapshot_version(k.latest_snapshot_version);
  st->set_uptime_seconds(seconds_since(start_));
  st->set_resumes(k.resumes);
  st->set_eval_policy_version(eval_.version_seen());
  st->set_eval_success_rate(eval_.success());
  st->set_recent_success_rate(loop_.recent_success_rate());
  st->set_update_busy_ratio(loop_.busy_ratio());
  for (const auto& [id, a] : actors_) {
    auto* as = st->add_actors();
    as->set_actor_id(id);
    as->set_last_seen_seconds_ago(seconds_since(a.last_seen));
    as->set_transitions(a.transitions);
    as->set_batches_lost(a.batches_lost);
  }
}

void LearnerService::answer_snapshot(const proto::SnapshotRequest& request) {
  const std::uint64_t latest = loop_.counters().latest_snapshot_version;
  const std::uint64_t v = request.version();
  const fs::path dir = fs::path(o_.run_dir) / "snapshots";
  const fs::path file = v == 0 ? dir / "latest" : dir / ("policy-" + std::to_string(v) + ".pb");
  std::error_code ec;
  if (latest == 0 || !fs::exists(file, ec)) {
    auto* e = reply_.mutable_error();
    e->set_code(proto::ERROR_NOT_FOUND);
    e->set_message(v == 0 ? "no snapshot written yet"
                          : "snapshot version " + std::to_string(v) + " not found (latest is " +
                                std::to_string(latest) + ")");
    return;
  }
  auto* sr = reply_.mutable_snapshot();
  sr->set_snapshot_file(common::read_file(file.string()));
  sr->set_version(v == 0 ? latest : v);
}

// An evaluation from the evaluator: recorded in the run directory by the
// loop (eval/, snapshots/best, metrics.jsonl), once per version.
void LearnerService::answer_evaluation(const proto::EvaluationReport& report) {
  const std::uint64_t v = report.policy_version();
  const std::string name = "policy-" + std::to_string(v);
  const fs::path recorded = fs::path(o_.run_dir) / "eval" / (name + ".json");
  std::error_code ec;
  if (fs::exists(recorded, ec)) {  // a retried report whose reply was lost
    auto* ack = reply_.mutable_evaluation();
    ack->set_already_recorded(true);
    ack->set_best_version(best_version_);
    ack->set_evaluated_version(eval_.version_seen());
    return;
  }
  const fs::path file = fs::path(o_.run_dir) / "snapshots" / (name + ".pb");
  policy::PolicySnapshot snapshot;
  try {
    snapshot = policy::load_snapshot(file.string());
  } catch (const std::exception& e) {
    reply_.mutable_error()->set_code(proto::ERROR_NOT_FOUND);
    reply_.mutable_error()->set_message("an evaluation of snapshot version " + std::to_string(v) +
                                        ", which this run cannot read: " + e.what());
    return;
  }
  try {
    const evaluator::EvalSummary eval = evaluation_from_wire(report.summary());
    const training::BestUpdate best = loop_.record_evaluation(snapshot, eval);
    if (!best.replaced_invalid.empty()) log_ << "[learner] " << best.replaced_invalid << "\n";
    best_version_ = best.best_version;
    eval_.record(v, eval);
    m_evaluations_.inc();
    auto* ack = reply_.mutable_evaluation();
    ack->set_is_best(best.is_best);
    ack->set_best_version(best.best_version);
    ack->set_evaluated_version(eval_.version_seen());
  } catch (const std::exception& e) {
    reply_.mutable_error()->set_code(proto::ERROR_INTERNAL);
    reply_.mutable_error()->set_message("the evaluation of policy " + std::to_string(v) +
                                        " could not be recorded: " + e.what());
    log_ << "[learner] " << reply_.error().message() << "\n" << std::flush;
  }
}

}  // namespace freefloat::services::detail
