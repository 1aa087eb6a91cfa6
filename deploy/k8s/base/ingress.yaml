# ingress-nginx: WebSocket /ws passes through (ingress-nginx upgrades by itself); long read and
# send timeouts so a streaming session is never cut by the proxy; cookie affinity keeps a
# viewer (GET / and its /ws, and its reconnects) on one pod while that pod is ready; a failed
# connect retries another pod. Set the host (and TLS) in your overlay.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: canopy-server
  annotations:
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-connect-timeout: "5"
    nginx.ingress.kubernetes.io/proxy-buffering: "off"
    nginx.ingress.kubernetes.io/proxy-body-size: 64k
    nginx.ingress.kubernetes.io/proxy-next-upstream: error timeout http_502 http_503
    nginx.ingress.kubernetes.io/proxy-next-upstream-tries: "3"
    nginx.ingress.kubernetes.io/affinity: cookie
    nginx.ingress.kubernetes.io/affinity-mode: persistent
    nginx.ingress.kubernetes.io/session-cookie-name: canopy_route
    nginx.ingress.kubernetes.io/session-cookie-path: /
    nginx.ingress.kubernetes.io/session-cookie-max-age: "86400"
    nginx.ingress.kubernetes.io/session-cookie-samesite: Lax
spec:
  ingressClassName: nginx
  rules:
    - host: canopy.example.com
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: canopy-server
                port:
                  name: http
