# Actors of the freefloat fleet on Kubernetes (docs/deployment.md
# "Kubernetes"): a Deployment; scale with
#   kubectl scale deployment/actor --replicas=8
# Each pod reaches the learner through the Service `learner` (learner.yaml)
# and, with no --id on its command line, gets a distinct actor id from the
# image's entrypoint (docker/entrypoint.sh: the last two bytes of the pod's
# IPv4 address). Same image and command line as deploy/docker-compose.yml.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: actor
  labels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: actor}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: actor}
  template:
    metadata:
      labels: {app.kubernetes.io/name: freefloat, app.kubernetes.io/component: actor}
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
        - name: actor
          image: freefloat:latest
          imagePullPolicy: IfNotPresent
          # args, not command: the image's entrypoint (actor id) stays.
          args:
            - freefloat
            - actor
            - --learner
            - learner:5555
            - --envs
            - "4"
            - --batch
            - "64"
            - --fleet-size
            - "3"   # = replicas: each actor does random_steps / K of the warm-up
            - --metrics
            - 0.0.0.0:9102
            - --allow-remote-metrics
            - --curve-client-key
            - /keys/actor-1.secret
            - --curve-server-key
            - /keys/learner.public
          ports:
            - {name: metrics, containerPort: 9102}
          # The loop turning (healthz) and the join answered (readyz).
          livenessProbe:
            httpGet: {path: /healthz, port: metrics}
            periodSeconds: 15
            failureThreshold: 3
          readinessProbe:
            httpGet: {path: /readyz, port: metrics}
            periodSeconds: 5
          resources:
            requests: {cpu: "1", memory: 256Mi}
          volumeMounts:
            - {name: keys, mountPath: /keys, readOnly: true}
      volumes:
        - name: curve-secret
          secret: {secretName: freefloat-curve-keys, defaultMode: 0440}
        - name: keys
          emptyDir: {medium: Memory}
