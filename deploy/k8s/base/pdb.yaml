# Voluntary disruptions (node drains, upgrades) take one pod at a time; its viewers reconnect
# to the others (SIGTERM -> close 1001).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: canopy-server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: canopy-server
