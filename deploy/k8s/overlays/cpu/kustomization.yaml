# CPU pods (Mesa llvmpipe): 2 sessions of 15 FPS per 2-CPU pod (deploy/README.md, sizing).
#   kubectl kustomize deploy/k8s/overlays/cpu | kubectl apply -f -
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
bases:
  - ../../base
commonLabels:
  canopy.dev/variant: cpu
patchesStrategicMerge:
  - deployment-cpu.yaml
images:
  - name: canopy-server
    newTag: latest
