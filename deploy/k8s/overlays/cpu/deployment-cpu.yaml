# llvmpipe renders on as many threads as LP_NUM_THREADS: match the CPU limit.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: canopy-server
spec:
  template:
    spec:
      containers:
        - name: canopy-server
          env:
            - name: LP_NUM_THREADS
              value: "2"
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 2Gi
