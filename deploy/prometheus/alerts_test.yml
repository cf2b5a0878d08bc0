# Unit tests of alerts.yml: promtool test rules deploy/prometheus/alerts_test.yml
# (tests/deploy runs it). Each alert fires on the series that should raise it
# and stays quiet on the healthy ones beside it.
rule_files: [alerts.yml]
evaluation_interval: 1m
tests:
  - interval: 1m
    input_series:
      - series: 'up{job="freefloat-learner", instance="learner:9100"}'
        values: '1 1 0 0 0 0'
      - series: 'freefloat_learner_actors{job="freefloat-learner"}'
        values: '3 3 3 0 0 0 0 0'
    alert_rule_test:
      - eval_time: 2m
        alertname: FreefloatLearnerDown
        exp_alerts: []
      - eval_time: 4m
        alertname: FreefloatLearnerDown
        exp_alerts:
          - exp_labels: {severity: critical, job: freefloat-learner, instance: "learner:9100"}
            exp_annotations:
              summary: "The learner's /metrics has not answered for 1 minute"
              description: "Training, the weights broadcast and the evaluator all stop with it; its log says why (docs/operations.md, Reliability)."
      - eval_time: 4m
        alertname: FreefloatNoActors
        exp_alerts: []
      - eval_time: 6m
        alertname: FreefloatNoActors
        exp_alerts:
          - exp_labels: {severity: critical, job: freefloat-learner}
            exp_annotations:
              summary: "No actor has sent data for 2 minutes"
              description: "Check the actor containers and their logs (join refused? CURVE key not listed? config hash differs?)."

  - interval: 1m
    input_series:
      # Updates stop at minute 10 while two actors keep sending.
      - series: 'freefloat_learner_updates_total{job="freefloat-learner"}'
        values: '0+100x10 1000x30'
      - series: 'freefloat_learner_actors{job="freefloat-learner"}'
        values: '2x40'
    alert_rule_test:
      - eval_time: 12m
        alertname: FreefloatLearnerStalled
        exp_alerts: []
      - eval_time: 30m
        alertname: FreefloatLearnerStalled
        exp_alerts:
          - exp_labels: {severity: warning, job: freefloat-learner}
            exp_annotations:
              summary: "Actors send data but the learner made no update in 10 minutes"
              description: "Either the replay is still below learning_starts (a large value with slow actors) or the loop is stuck; /healthz and the learner log tell which."

  - interval: 1m
    input_series:
      - series: 'freefloat_learner_frames_rejected_total{reason="malformed"}'
        values: '0 0 0 0 0 0 500 1000 1500'
      - series: 'freefloat_learner_frames_rejected_total{reason="run_id"}'
        values: '0 1 2 3 4 5 5 5 5'
      - series: 'freefloat_learner_batches_refused_too_many_actors_total'
        values: '0x8'
    alert_rule_test:
      - eval_time: 5m
        alertname: FreefloatIngestRejectsRising
        exp_alerts: []
      - eval_time: 8m
        alertname: FreefloatIngestRejectsRising
        exp_alerts:
          - exp_labels: {severity: warning}
            exp_annotations:
              summary: "The learner refuses ingest frames (1502 in 5 minutes)"
              description: "By reason in freefloat_learner_frames_rejected_total{reason}: a peer of another run or version, malformed traffic, or more actor ids than --max-actors."

  - interval: 5m
    input_series:
      # 0.9 for an hour, then 0.5 for an hour: a regression; a steady 0.6 beside it.
      - series: 'freefloat_eval_success_ratio{job="freefloat-learner"}'
        values: '0.9x12 0.5x12'
      - series: 'freefloat_eval_success_ratio{job="steady"}'
        values: '0.6x24'
    alert_rule_test:
      - eval_time: 60m
        alertname: FreefloatEvaluationRegressed
        exp_alerts: []
      - eval_time: 100m
        alertname: FreefloatEvaluationRegressed
        exp_alerts:
          - exp_labels: {severity: warning, job: freefloat-learner}
            exp_annotations:
              summary: "Evaluation success is more than 20 points below its best of the last 2 hours"
              description: "The newest snapshots score worse than earlier ones; snapshots/best keeps the best (freefloat pull --best)."

  - interval: 1m
    input_series:
      # Checkpoints every minute until minute 5 (time() is 0 at the start).
      - series: 'freefloat_learner_last_checkpoint_timestamp_seconds{job="freefloat-learner"}'
        values: '0 60 120 180 240 300 300x20'
      - series: 'freefloat_learner_last_checkpoint_timestamp_seconds{job="no-checkpoints"}'
        values: '0x25'
      - series: 'freefloat_learner_run_dir_free_bytes{job="freefloat-learner"}'
        values: '5e9x5 5e8x20'
      - series: 'freefloat_learner_write_failures_total{job="freefloat-learner", file="checkpoint"}'
        values: '0x5 1 2 3x15'
      - series: 'freefloat_learner_write_failures_total{job="freefloat-learner", file="snapshot"}'
        values: '0x25'
      - series: 'freefloat_learner_updates_undone_total{job="freefloat-learner"}'
        values: '0x5 50x20'
    alert_rule_test:
      - eval_time: 10m
        alertname: FreefloatCheckpointStale
        exp_alerts: []
      - eval_time: 20m
        alertname: FreefloatCheckpointStale
        exp_alerts:
          - exp_labels: {severity: warning, job: freefloat-learner}
            exp_annotations:
              summary: "The learner's newest checkpoint is more than 10 minutes old"
              description: "checkpoint.every_seconds is 60 by default; failed writes are counted in freefloat_learner_write_failures_total."
      - eval_time: 8m
        alertname: FreefloatRunDiskLow
        exp_alerts: []
      - eval_time: 12m
        alertname: FreefloatRunDiskLow
        exp_alerts:
          - exp_labels: {severity: warning, job: freefloat-learner}
            exp_annotations:
              summary: "Less than 1 GiB free for the run directory"
              description: "Snapshots and checkpoints fail when it fills (training goes on); snapshots.keep_last bounds the snapshots kept."
      - eval_time: 7m
        alertname: FreefloatWritesFailing
        exp_alerts:
          - exp_labels: {severity: warning, job: freefloat-learner, file: checkpoint}
            exp_annotations:
              summary: "The learner could not write a checkpoint in the last 10 minutes"
              description: "Training goes on, but a lost checkpoint means a resumed run starts further back."
      - eval_time: 24m
        alertname: FreefloatWritesFailing
        exp_alerts: []
      - eval_time: 7m
        alertname: FreefloatUpdatesUndone
        exp_alerts:
          - exp_labels: {severity: warning, job: freefloat-learner}
            exp_annotations:
              summary: "More than 10 learner updates were undone for non-finite losses in 10 minutes"
              description: "The critic diverges or a peer sends extreme rewards; the learner restores its last finite state each time."

  - interval: 1m
    input_series:
      - series: 'freefloat_bridge_state{job="freefloat-bridge", state="fault"}'
        values: '0 0 1 1'
      - series: 'freefloat_bridge_state{job="freefloat-bridge", state="idle"}'
        values: '1 1 0 0'
    alert_rule_test:
      - eval_time: 1m
        alertname: FreefloatBridgeFault
        exp_alerts: []
      - eval_time: 3m
        alertname: FreefloatBridgeFault
        exp_alerts:
          - exp_labels: {severity: critical, job: freefloat-bridge, state: fault}
            exp_annotations:
              summary: "The hardware bridge is in its fault state"
              description: "Robots hold; a mission needs a reset by a local or --operator-key client (docs/bridge.md)."
