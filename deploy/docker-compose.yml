# The freefloat training fleet on docker compose (how to run it:
# docs/deployment.md). One learner, N actors, one evaluator; the HIL bridge
# and its robot simulators under the `hil` profile; Prometheus under the
# `monitoring` profile. Every ZeroMQ socket runs CURVE: the one-shot `keygen`
# service fills the `keys` volume once (freefloat keygen --fleet: a pair per
# role and the allow-lists), and the learner and the bridge admit only those
# keys. The same file deploys as a Docker Swarm stack
# (`docker stack deploy`, docs/deployment.md "Several hosts").
#
# Knobs come from deploy/.env (copy deploy/.env.example) and the mounted
# training config (deploy/config/*.yaml, keys in docs/configuration.md,
# scenarios spec §5, hyper-parameters spec §6):
#   cd deploy && cp .env.example .env && docker-compose up -d
#   docker-compose up -d --scale actor=8          # or ACTORS=8 in .env
#
# Service flags: docs/operations.md. Every `freefloat ...` command line here is
# run through the real binary's parser by tests/deploy/compose_test.cpp, and
# the whole topology runs as local processes in
# tests/deploy/compose_topology_test.cpp.
version: "3.9"

x-freefloat: &freefloat
  image: ${FREEFLOAT_IMAGE:-freefloat:latest}
  init: true
  networks: [fleet]
  logging:
    driver: json-file
    options: {max-size: "10m", max-file: "3"}

services:
  keygen:
    <<: *freefloat
    # One-shot, before the others: existing keys are kept, so it runs at every
    # `up` and changes nothing once they are made (docs/deployment.md "CURVE keys").
    command: [freefloat, keygen, --fleet, /keys, --actors, "${ACTOR_KEYS:-16}"]
    volumes:
      - keys:/keys
    restart: "no"
    deploy:
      restart_policy: {condition: none}

  learner:
    <<: *freefloat
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        BASE_IMAGE: ${BASE_IMAGE:-debian:bookworm-slim}
    # Binds every interface of its container (hence --allow-remote): actors
    # reach it by the service name `learner` on the fleet network. Ports:
    # ingest 5555, broadcast 5556, requests 5557, /metrics 9100.
    command:
      - freefloat
      - learner
      # a restarted container continues from its newest checkpoint (docs/operations.md)
      - --resume-if-checkpoint
      - --config
      - /config/train.yaml
      - --run-dir
      - /runs/${RUN_NAME:-fleet}
      - --learner
      - 0.0.0.0:5555
      - --metrics
      - 0.0.0.0:9100
      - --allow-remote
      - --publish-every
      - "${PUBLISH_EVERY:-100}"
      - --curve-server-key
      - /keys/learner.secret
      - --curve-authorized
      - /keys/authorized
    volumes:
      - runs:/runs
      - keys:/keys:ro
      - ${TRAIN_CONFIG:-./config/train.yaml}:/config/train.yaml:ro
    depends_on:
      keygen: {condition: service_completed_successfully}
    ports:
      # Published on the host (loopback by default): `freefloat status` and
      # `pull` from the host, and actors of other hosts (LEARNER_PUBLISH=0.0.0.0).
      - "${LEARNER_PUBLISH:-127.0.0.1}:${LEARNER_PORTS:-5555-5557}:5555-5557"
      - "${LEARNER_PUBLISH:-127.0.0.1}:${METRICS_PORT:-9100}:9100"
    healthcheck:
      test: ["CMD", "freefloat", "status", "--learner", "127.0.0.1:5555", "--curve-client-key",
             "/keys/learner.secret", "--curve-server-key", "/keys/learner.public"]
      interval: 15s
      timeout: 10s
      retries: 3
      start_period: 20s
    stop_grace_period: 60s   # SIGTERM -> final snapshot + summary.json
    # A crashed learner comes back and resumes from its newest checkpoint
    # (--resume-if-checkpoint above); a finished run (budget reached, exit 0)
    # stays finished, and a config error stops after 3 tries. A crash does
    # happen rarely: libzmq 4.3.4 (Debian 12) can abort the process with
    # "Assertion failed: !_io_error (src/stream_engine_base.cpp:331)" when a
    # peer disconnects while output is pending (zeromq/libzmq#4841).
    restart: "on-failure:3"
    deploy:
      replicas: 1
      placement:
        constraints: ["node.labels.freefloat.learner == true"]
      restart_policy: {condition: on-failure, max_attempts: 3}

  actor:
    <<: *freefloat
    # No --id: the entrypoint (docker/entrypoint.sh) gives each replica a
    # distinct one, from FREEFLOAT_ACTOR_ID ({{.Task.Slot}} under swarm) or the
    # container's address. ZeroMQ reconnects by name if the learner restarts.
    # --fleet-size: each actor does random_steps / K of the warm-up; keep it
    # equal to the replica count (ACTORS) when scaling with --scale.
    command:
      - freefloat
      - actor
      - --learner
      - learner:5555
      - --envs
      - "${ENVS_PER_ACTOR:-4}"
      - --batch
      - "${ACTOR_BATCH:-64}"
      - --fleet-size
      - "${ACTORS:-3}"
      # /metrics, /healthz, /readyz of each replica (docs/operations.md)
      - --metrics
      - 0.0.0.0:9102
      - --allow-remote-metrics
      # This host's actors share the pair ACTOR_KEY names (docs/deployment.md "CURVE keys").
      - --curve-client-key
      - /keys/${ACTOR_KEY:-actor-1}.secret
      - --curve-server-key
      - /keys/learner.public
    volumes:
      - keys:/keys:ro
    environment:
      FREEFLOAT_ACTOR_ID: "{{.Task.Slot}}"
    depends_on:
      keygen: {condition: service_completed_successfully}
      learner: {condition: service_started}
    restart: unless-stopped
    deploy:
      replicas: ${ACTORS:-3}
      restart_policy: {condition: any}

  evaluator:
    <<: *freefloat
    # A client of the learner's request port like the tools: it pulls every
    # new snapshot, scores it on the run's fixed suite and reports the result
    # back (the learner writes eval/policy-N.json). No volume: it can run on
    # any host that reaches the learner.
    # /metrics, /healthz, /readyz on 9103 (docs/operations.md).
    command: [freefloat, evaluator, --learner, "learner:5555", --metrics, "0.0.0.0:9103",
              --allow-remote-metrics, --curve-client-key, /keys/evaluator.secret,
              --curve-server-key, /keys/learner.public]
    volumes:
      - keys:/keys:ro
    depends_on:
      keygen: {condition: service_completed_successfully}
      learner: {condition: service_started}
    restart: unless-stopped
    deploy:
      replicas: 1

  # --- hardware-in-the-loop (spec §8): `docker-compose --profile hil up` ---
  robot-sim-a:
    <<: *freefloat
    profiles: [hil]
    # A simulated FANUC controller (Stream Motion on UDP 60015, docs/stream-motion.md).
    command:
      - freefloat
      - robot-sim
      - --host
      - 0.0.0.0
      - --port
      - "60015"
      - --model
      - /opt/freefloat/configs/testbed/m20id25.yaml
  robot-sim-b:
    <<: *freefloat
    profiles: [hil]
    # A simulated FANUC controller (Stream Motion on UDP 60015, docs/stream-motion.md).
    command:
      - freefloat
      - robot-sim
      - --host
      - 0.0.0.0
      - --port
      - "60015"
      - --model
      - /opt/freefloat/configs/testbed/m20id25.yaml
  bridge:
    <<: *freefloat
    profiles: [hil]
    # The testbed service (spec §8, docs/stream-motion.md): JSON mission
    # requests on a ZeroMQ REP socket, the newest snapshot pulled from the
    # learner's request port, robots A and B streamed over Stream Motion. For
    # the real testbed point --robot-a/--robot-b at the controllers.
    command:
      - freefloat
      - bridge
      - serve
      # Reachable from the fleet network (camera pipeline, Prometheus): a
      # non-loopback bind needs --allow-remote and CURVE; the bridge admits the
      # keys of /keys/bridge-clients (the operator's) and pulls from the
      # learner with its own pair.
      - --listen
      - tcp://0.0.0.0:5590
      - --allow-remote
      - --learner
      - tcp://learner:5557
      - --robot-a
      - udp://robot-sim-a:60015
      - --robot-b
      - udp://robot-sim-b:60015
      - --testbed
      - /opt/freefloat/configs/testbed/testbed.yaml
      - --metrics-host
      - 0.0.0.0
      - --metrics-port
      - "9101"
      - --curve-server-key
      - /keys/bridge.secret
      - --curve-authorized
      - /keys/bridge-clients
      - --learner-curve-client-key
      - /keys/bridge.secret
      - --learner-curve-server-key
      - /keys/learner.public
    volumes:
      - keys:/keys:ro
    depends_on:
      keygen: {condition: service_completed_successfully}
      learner: {condition: service_started}
      robot-sim-a: {condition: service_started}
      robot-sim-b: {condition: service_started}
    # It pulls a snapshot at start: retried until the learner has one.
    restart: on-failure

  # --- monitoring: `docker-compose --profile monitoring up` ---
  prometheus:
    image: ${PROMETHEUS_IMAGE:-freefloat/prometheus:latest}
    build:
      context: ..
      dockerfile: docker/prometheus.Dockerfile
      args:
        BASE_IMAGE: ${BASE_IMAGE:-debian:bookworm-slim}
    profiles: [monitoring]
    networks: [fleet]
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
      - --web.listen-address=0.0.0.0:9090
    volumes:
      - ./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - ./prometheus/alerts.yml:/etc/prometheus/alerts.yml:ro
      - prometheus:/prometheus
    ports:
      - "${PROMETHEUS_PUBLISH:-127.0.0.1}:${PROMETHEUS_PORT:-9090}:9090"

networks:
  fleet: {}

volumes:
  runs: {}
  keys: {}
  prometheus: {}
