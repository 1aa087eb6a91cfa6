# One nvidia.com/gpu per pod, scheduled only on GPU nodes (label set by NVIDIA GPU feature
# discovery; the taint is the usual one on dedicated GPU pools).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: canopy-server
spec:
  template:
    spec:
      nodeSelector:
        nvidia.com/gpu.present: "true"
      tolerations:
        - key: nvidia.com/gpu
          operator: Exists
          effect: NoSchedule
      containers:
        - name: canopy-server
          env:
            - name: NVIDIA_DRIVER_CAPABILITIES
              value: graphics,compute,utility
          resources:
            requests:
              cpu: "4"
              memory: 2Gi
            limits:
              cpu: "4"
              memory: 4Gi
              nvidia.com/gpu: 1
