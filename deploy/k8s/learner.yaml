# Learner of the freefloat fleet on Kubernetes (docs/deployment.md
# "Kubernetes"): a one-replica StatefulSet whose volume claim holds the run
# directory, and the Service `learner` the actors and the evaluator
# (evaluator.yaml) connect to by name.
# Same image, ports and command lines as deploy/docker-compose.yml (checked by
# tests/deploy/compose_test.cpp). The training config comes from the
# ConfigMap `freefloat-config`:
#   kubectl create configmap freefloat-config --from-file=train.yaml=deploy/config/train.yaml
apiVersion: v1
kind: Service
metadata:
  name: learner
  labels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: learner}
  annotations:
    prometheus.io/scrape: "true"
    prometheus.io/port: "9100"
    prometheus.io/path: /metrics
spec:
  selector: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: learner}
  ports:
    - {name: ingest, port: 5555, targetPort: ingest}
    - {name: broadcast, port: 5556, targetPort: broadcast}
    - {name: requests, port: 5557, targetPort: requests}
    - {name: metrics, port: 9100, targetPort: metrics}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: learner
  labels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: learner}
spec:
  serviceName: learner
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: learner}
  template:
    metadata:
      labels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: learner}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      # SIGTERM -> final snapshot + summary.json before the pod goes.
      terminationGracePeriodSeconds: 60
      # The CURVE keys (docs/deployment.md "Kubernetes"): the Secret
      # freefloat-curve-keys (files of `freefloat keygen --fleet`) is mounted
      # group-readable, which the services refuse for a secret key; this copy
      # into a memory volume owned by the pod's user makes them owner-only.
      initContainers:
        - name: keys
          image: freefloat:latest
          imagePullPolicy: IfNotPresent
          command: [sh, -c, "cp /curve-secret/* /keys/ && chmod 0600 /keys/*.secret"]
          volumeMounts:
            - {name: curve-secret, mountPath: /curve-secret, readOnly: true}
            - {name: keys, mountPath: /keys}
      containers:
        - name: learner
          image: freefloat:latest
          imagePullPolicy: IfNotPresent
          # args, not command: the image's entrypoint stays, as under compose.
          args:
            - freefloat
            - learner
            # a restarted container continues from its newest checkpoint (docs/operations.md)
            - --resume-if-checkpoint
            - --config
            - /config/train.yaml
            - --run-dir
            - /runs/fleet
            - --learner
            - 0.0.0.0:5555
            - --metrics
            - 0.0.0.0:9100
            - --allow-remote
            # no CURVE keys mounted here: the open bind is asked for by name
            - --publish-every
            - "100"
            - --curve-server-key
            - /keys/learner.secret
            - --curve-authorized
            - /keys/authorized
          ports:
            - {name: ingest, containerPort: 5555}
            - {name: broadcast, containerPort: 5556}
            - {name: requests, containerPort: 5557}
            - {name: metrics, containerPort: 9100}
          readinessProbe:
            exec:
              command: ["freefloat", "status", "--learner", "127.0.0.1:5555", "--curve-client-key",
                        "/keys/learner.secret", "--curve-server-key", "/keys/learner.public"]
            initialDelaySeconds: 10
            periodSeconds: 15
            timeoutSeconds: 10
          livenessProbe:
            exec:
              command: ["freefloat", "status", "--learner", "127.0.0.1:5555", "--curve-client-key",
                        "/keys/learner.secret", "--curve-server-key", "/keys/learner.public"]
            initialDelaySeconds: 30
            periodSeconds: 30
            timeoutSeconds: 10
            failureThreshold: 4
          resources:
            requests: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: runs, mountPath: /runs}
            - {name: config, mountPath: /config, readOnly: true}
            - {name: keys, mountPath: /keys, readOnly: true}
      volumes:
        - name: config
          configMap: {name: freefloat-config}
        - name: curve-secret
          secret: {secretName: freefloat-curve-keys, defaultMode: 0440}
        - name: keys
          emptyDir: {medium: Memory}
  volumeClaimTemplates:
    - metadata:
        name: runs
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 10Gi}
