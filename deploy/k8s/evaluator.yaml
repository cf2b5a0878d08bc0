# The evaluator of the freefloat fleet on Kubernetes (docs/deployment.md
# "Kubernetes"): a one-replica Deployment, a client of the learner's request
# port through the Service `learner` (learner.yaml). It pulls every new
# snapshot, scores it on the run's fixed suite and reports the result back;
# the learner writes it into its run directory, so no volume is shared.
# Same image and command line as deploy/docker-compose.yml.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: evaluator
  labels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: evaluator}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: evaluator}
  template:
    metadata:
      labels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: evaluator}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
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
        - name: evaluator
          image: freefloat:latest
          imagePullPolicy: IfNotPresent
          args: [freefloat, evaluator, --learner, "learner:5555", --metrics, "0.0.0.0:9103",
                 --allow-remote-metrics, --curve-client-key, /keys/evaluator.secret,
                 --curve-server-key, /keys/learner.public]
          ports:
            - {name: metrics, containerPort: 9103}
          # A turn of its loop may be a whole evaluation: liveness is generous.
          livenessProbe:
            httpGet: {path: /healthz, port: metrics}
            periodSeconds: 30
            failureThreshold: 3
          readinessProbe:
            httpGet: {path: /readyz, port: metrics}
            periodSeconds: 10
          resources:
            requests: {cpu: "1", memory: 512Mi}
          volumeMounts:
            - {name: keys, mountPath: /keys, readOnly: true}
      volumes:
        - name: curve-secret
          secret: {secretName: freefloat-curve-keys, defaultMode: 0440}
        - name: keys
          emptyDir: {medium: Memory}
