# Prometheus for the `monitoring` profile of deploy/docker-compose.yml, from
# Debian's own package, so it builds offline from the same base image as the
# project (docker/build-base-image.sh) when no registry is reachable:
#   docker-compose -f deploy/docker-compose.yml --profile monitoring build prometheus
# With a registry, PROMETHEUS_IMAGE=prom/prometheus:v2.42.0 works as well (same flags).
ARG BASE_IMAGE=debian:bookworm-slim
FROM ${BASE_IMAGE}
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update && apt-get install -y --no-install-recommends prometheus \
 && rm -rf /var/lib/apt/lists/* \
 && mkdir -p /prometheus && chown prometheus:prometheus /prometheus
USER prometheus
EXPOSE 9090
ENTRYPOINT ["/usr/bin/prometheus"]
CMD ["--config.file=/etc/prometheus/prometheus.yml", "--storage.tsdb.path=/prometheus"]
