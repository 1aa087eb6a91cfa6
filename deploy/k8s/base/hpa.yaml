# Scale on open sessions per pod (canopy_sessions from /metrics, served to the HPA as a pods
# metric by Prometheus Adapter: see ../prometheus-adapter/values.yaml). Target = about 75 % of
# max_sessions (server.json: 2 on a 2-CPU llvmpipe pod), so new viewers find room while a new
# pod starts (GL context + scene: seconds). Scale-down is slow: removing a pod moves viewers.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: canopy-server
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: canopy-server
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Pods
      pods:
        metric:
          name: canopy_sessions
        target:
          type: AverageValue
          averageValue: 1500m
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies:
        - type: Pods
          value: 4
          periodSeconds: 60
    scaleDown:
      stabilizationWindowSeconds: 600
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
