# kubectl apply -k deploy/k8s   (after creating the ConfigMap freefloat-config,
# docs/deployment.md "Kubernetes").
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - learner.yaml
  - actor.yaml
  - evaluator.yaml
