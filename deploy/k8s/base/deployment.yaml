# canopy-server pods. One pod = one canopy-server process = one GL context (llvmpipe here;
# the gpu overlay adds an nvidia.com/gpu). Probes:
#   startup   GET /metrics until the port is bound (GL context + scene built first);
#   readiness GET /healthz: 200 while it accepts sessions, 503 when full (sessions ==
#             max_sessions) or stopping, so the Service sends new viewers elsewhere;
#   liveness  GET /metrics: 200 whenever the service loop runs, full or not.
# Termination: preStop waits 10 s so endpoints and the ingress drop the pod first; then SIGTERM
# makes canopy-server close every session with 1001 (viewers reconnect through the ingress to
# another pod) and exit 0 within 3 s; 30 s of grace covers both.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: canopy-server
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: canopy-server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: canopy-server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: canopy-server
      containers:
        - name: canopy-server
          image: canopy-server:latest
          imagePullPolicy: IfNotPresent
          args:
            - --host
            - 0.0.0.0
            - --port
            - "8080"
            - --config
            - /etc/canopy/server.json
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          env:
            - name: CANOPY_TOKEN
              valueFrom:
                secretKeyRef:
                  name: canopy-server-token
                  key: token
                  optional: true
            - name: XDG_CACHE_HOME
              value: /tmp/canopy-cache
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 2Gi
          startupProbe:
            httpGet:
              path: /metrics
              port: http
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 90
          readinessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            successThreshold: 1
            failureThreshold: 1
          livenessProbe:
            httpGet:
              path: /metrics
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            preStop:
              exec:
                command: ["sleep", "10"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/canopy
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: canopy-server-config
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
