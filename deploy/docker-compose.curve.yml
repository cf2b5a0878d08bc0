# The fleet's CURVE keys from files of this host, as compose (or swarm)
# secrets, instead of the `keys` volume docker-compose.yml's keygen service
# fills (docs/deployment.md "CURVE keys"): for a fleet on several hosts,
# where one volume cannot reach every container, or for keys kept elsewhere.
# The command lines are docker-compose.yml's with each /keys/NAME path
# replaced by its secret /run/secrets/SECRET. Make the files once with
#   freefloat keygen --fleet KEYS_DIR --actors N
# (a pair per role and the allow-lists authorized and bridge-clients), then
#   docker-compose -f docker-compose.yml -f docker-compose.curve.yml up -d
# This host's actors use the pair ACTOR_KEY names (actor-1).
version: "3.9"

services:
  learner:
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
      - /run/secrets/learner_secret
      - --curve-authorized
      - /run/secrets/curve_authorized
    healthcheck:
      test:
        - CMD
        - freefloat
        - status
        - --learner
        - 127.0.0.1:5555
        - --curve-client-key
        - /run/secrets/learner_secret
        - --curve-server-key
        - /run/secrets/learner_public
    secrets:
      - {source: learner_secret, uid: "10001", gid: "10001", mode: 0400}
      - {source: learner_public, uid: "10001", gid: "10001", mode: 0444}
      - {source: curve_authorized, uid: "10001", gid: "10001", mode: 0444}

  actor:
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
      - --curve-client-key
      - /run/secrets/actor_secret
      - --curve-server-key
      - /run/secrets/learner_public
    secrets:
      - {source: actor_secret, uid: "10001", gid: "10001", mode: 0400}
      - {source: learner_public, uid: "10001", gid: "10001", mode: 0444}

  evaluator:
    # A client of the learner with its own key pair.
    command:
      - freefloat
      - evaluator
      - --learner
      - learner:5555
      - --metrics
      - 0.0.0.0:9103
      - --allow-remote-metrics
      - --curve-client-key
      - /run/secrets/evaluator_secret
      - --curve-server-key
      - /run/secrets/learner_public
    secrets:
      - {source: evaluator_secret, uid: "10001", gid: "10001", mode: 0400}
      - {source: learner_public, uid: "10001", gid: "10001", mode: 0444}


  bridge:
    # The testbed service as a CURVE server: only the clients listed in
    # KEYS_DIR/bridge-clients (operators, camera pipeline) reach it, and it
    # pulls policies from the learner as a CURVE client with its own key pair
    # (bridge.public is on the learner's allow-list).
    command:
      - freefloat
      - bridge
      - serve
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
      - /run/secrets/bridge_secret
      - --curve-authorized
      - /run/secrets/bridge_clients
      - --learner-curve-client-key
      - /run/secrets/bridge_secret
      - --learner-curve-server-key
      - /run/secrets/learner_public
    secrets:
      - {source: bridge_secret, uid: "10001", gid: "10001", mode: 0400}
      - {source: bridge_clients, uid: "10001", gid: "10001", mode: 0444}
      - {source: learner_public, uid: "10001", gid: "10001", mode: 0444}

secrets:
  learner_secret:
    file: ${KEYS_DIR:-./keys}/learner.secret
  learner_public:
    file: ${KEYS_DIR:-./keys}/learner.public
  actor_secret:
    file: ${KEYS_DIR:-./keys}/${ACTOR_KEY:-actor-1}.secret
  evaluator_secret:
    file: ${KEYS_DIR:-./keys}/evaluator.secret
  curve_authorized:
    file: ${KEYS_DIR:-./keys}/authorized
  bridge_secret:
    file: ${KEYS_DIR:-./keys}/bridge.secret
  bridge_clients:
    file: ${KEYS_DIR:-./keys}/bridge-clients
