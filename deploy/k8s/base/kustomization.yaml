# Canopy on Kubernetes: the base (CPU-sized). Build an overlay, not this folder:
#   kubectl kustomize deploy/k8s/overlays/cpu | kubectl apply -f -
# Written for both kustomize v2 (kubectl <= 1.20, Debian's kubernetes-client) and v5.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
commonLabels:
  app.kubernetes.io/name: canopy-server
  app.kubernetes.io/part-of: canopy
resources:
  - deployment.yaml
  - service.yaml
  - ingress.yaml
  - hpa.yaml
  - pdb.yaml
configMapGenerator:
  - name: canopy-server-config
    files:
      - server.json
