# Prometheus scrape config of the `monitoring` profile (deploy/docker-compose.yml):
# the learner's /metrics (metric names: docs/operations.md "Monitoring") by its
# service name on the fleet network, and the HIL bridge's (hil profile).
global:
  scrape_interval: 5s
  evaluation_interval: 15s
scrape_configs:
  - job_name: freefloat-learner
    static_configs:
      - targets: ["learner:9100"]
  # The bridge runs only under the hil profile; without it this target is down.
  - job_name: freefloat-bridge
    static_configs:
      - targets: ["bridge:9101"]
