# 75 % of the GPU pods' max_sessions (32; a starting point: measure it, deploy/README.md).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: canopy-server
spec:
  minReplicas: 1
  maxReplicas: 8
  metrics:
    - type: Pods
      pods:
        metric:
          name: canopy_sessions
        target:
          type: AverageValue
          averageValue: "24"
