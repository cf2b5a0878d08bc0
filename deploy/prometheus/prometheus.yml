# Prometheus scrape config of the `monitoring` profile (deploy/docker-compose.yml):
# the learner's /metrics (metric names: docs/operations.md "Monitoring") by its
# service name on the fleet network. (The HIL bridge's /metrics joins when
# `bridge serve` can bind beyond loopback.)
global:
  scrape_interval: 5s
  evaluation_interval: 15s
scrape_configs:
  - job_name: freefloat-learner
    static_configs:
      - targets: ["learner:9100"]
