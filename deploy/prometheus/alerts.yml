# Alert rules of the `monitoring` profile (loaded by prometheus.yml). Metric
# names: docs/operations.md "Metrics". Each rule has a unit test in
# alerts_test.yml (`promtool test rules deploy/prometheus/alerts_test.yml`,
# run by tests/deploy).
groups:
  - name: freefloat-fleet
    rules:
      - alert: FreefloatLearnerDown
        expr: up{job="freefloat-learner"} == 0
        for: 1m
        labels: {severity: critical}
        annotations:
          summary: "The learner's /metrics has not answered for 1 minute"
          description: "Training, the weights broadcast and the evaluator all stop with it; its log says why (docs/operations.md, Reliability)."
      - alert: FreefloatNoActors
        expr: freefloat_learner_actors == 0
        for: 2m
        labels: {severity: critical}
        annotations:
          summary: "No actor has sent data for 2 minutes"
          description: "Check the actor containers and their logs (join refused? CURVE key not listed? config hash differs?)."
      - alert: FreefloatLearnerStalled
        expr: increase(freefloat_learner_updates_total[10m]) == 0 and freefloat_learner_actors > 0
        for: 5m
        labels: {severity: warning}
        annotations:
          summary: "Actors send data but the learner made no update in 10 minutes"
          description: "Either the replay is still below learning_starts (a large value with slow actors) or the loop is stuck; /healthz and the learner log tell which."
      - alert: FreefloatIngestRejectsRising
        expr: sum(increase(freefloat_learner_frames_rejected_total[5m])) > 100 or sum(increase(freefloat_learner_batches_refused_too_many_actors_total[5m])) > 0
        labels: {severity: warning}
        annotations:
          summary: "The learner refuses ingest frames ({{ $value | printf \"%.0f\" }} in 5 minutes)"
          description: "By reason in freefloat_learner_frames_rejected_total{reason}: a peer of another run or version, malformed traffic, or more actor ids than --max-actors."
      - alert: FreefloatEvaluationRegressed
        expr: max_over_time(freefloat_eval_success_ratio[2h]) - freefloat_eval_success_ratio > 0.2
        for: 30m
        labels: {severity: warning}
        annotations:
          summary: "Evaluation success is more than 20 points below its best of the last 2 hours"
          description: "The newest snapshots score worse than earlier ones; snapshots/best keeps the best (freefloat pull --best)."
      - alert: FreefloatCheckpointStale
        expr: freefloat_learner_last_checkpoint_timestamp_seconds > 0 and time() - freefloat_learner_last_checkpoint_timestamp_seconds > 600
        labels: {severity: warning}
        annotations:
          summary: "The learner's newest checkpoint is more than 10 minutes old"
          description: "checkpoint.every_seconds is 60 by default; failed writes are counted in freefloat_learner_write_failures_total."
      - alert: FreefloatRunDiskLow
        expr: freefloat_learner_run_dir_free_bytes < 1073741824
        for: 5m
        labels: {severity: warning}
        annotations:
          summary: "Less than 1 GiB free for the run directory"
          description: "Snapshots and checkpoints fail when it fills (training goes on); snapshots.keep_last bounds the snapshots kept."
      - alert: FreefloatWritesFailing
        expr: increase(freefloat_learner_write_failures_total[10m]) > 0
        labels: {severity: warning}
        annotations:
          summary: "The learner could not write a {{ $labels.file }} in the last 10 minutes"
          description: "Training goes on, but a lost checkpoint means a resumed run starts further back."
      - alert: FreefloatUpdatesUndone
        expr: increase(freefloat_learner_updates_undone_total[10m]) > 10
        labels: {severity: warning}
        annotations:
          summary: "More than 10 learner updates were undone for non-finite losses in 10 minutes"
          description: "The critic diverges or a peer sends extreme rewards; the learner restores its last finite state each time."
      - alert: FreefloatBridgeFault
        expr: freefloat_bridge_state{state="fault"} == 1
        labels: {severity: critical}
        annotations:
          summary: "The hardware bridge is in its fault state"
          description: "Robots hold; a mission needs a reset by a local or --operator-key client (docs/bridge.md)."
