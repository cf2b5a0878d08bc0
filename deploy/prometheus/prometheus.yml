# Prometheus scrape config of the `monitoring` profile (deploy/docker-compose.yml):
# the learner's /metrics (metric names: docs/operations.md "Monitoring") by its
# service name on the fleet network, and the HIL bridge's when the `hil`
# profile runs (otherwise that target shows as down: up == 0).
global:
  scrape_interval: 5s
  evaluation_interval: 15s
scrape_configs:
  - job_name: freefloat-learner
    static_configs:
      - targets: ["learner:9100"]
  - job_name: freefloat-bridge
    static_configs:
      - targets: ["bridge:9101"]
