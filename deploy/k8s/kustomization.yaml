# `kubectl apply -k deploy/k8s`: the adavlg stack on Kubernetes, one Deployment and Service per
# service (the same image and commands as docker-compose.yml and `adavlg up`).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: adavlg
resources:
  - config.yaml
  - perception.yaml
  - reasoner.yaml
  - mapper.yaml
  - scorer.yaml
  - tracker.yaml
  - gateway.yaml
