# NVIDIA GPU pods: one GPU each, EGL device platform, more sessions per pod.
#   kubectl kustomize deploy/k8s/overlays/gpu | kubectl apply -f -
# Needs the NVIDIA device plugin (or GPU Operator) on the GPU nodes.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
bases:
  - ../../base
commonLabels:
  canopy.dev/variant: gpu
patchesStrategicMerge:
  - deployment-gpu.yaml
  - hpa-gpu.yaml
configMapGenerator:
  - name: canopy-server-config
    behavior: replace
    files:
      - server.json
images:
  - name: canopy-server
    newTag: latest
