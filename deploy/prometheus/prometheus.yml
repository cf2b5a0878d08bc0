# Prometheus scrape config of the `monitoring` profile (deploy/docker-compose.yml):
# the learner's and the actors' /metrics (metric names: docs/operations.md
# "Monitoring") by service name on the fleet network, and the HIL bridge's
# (hil profile).
global:
  scrape_interval: 5s
  evaluation_interval: 15s
# Alert rules (their unit tests: alerts_test.yml). Alertmanager is not part
# of the profile: the alerts show on Prometheus' /alerts page, and an
# `alerting:` block here sends them on.
rule_files: [alerts.yml]
scrape_configs:
  - job_name: freefloat-learner
    static_configs:
      - targets: ["learner:9100"]
  # Every actor replica: the service name resolves to all of their addresses.
  - job_name: freefloat-actor
    dns_sd_configs:
      - names: ["actor"]
        type: A
        port: 9102
  - job_name: freefloat-evaluator
    static_configs:
      - targets: ["evaluator:9103"]
  # The bridge runs only under the hil profile; without it this target is down.
  - job_name: freefloat-bridge
    static_configs:
      - targets: ["bridge:9101"]
