# ClusterIP in front of the ready pods (readiness = /healthz, so full pods drop out).
# Stickiness is the Ingress's cookie; the Service itself balances per connection.
apiVersion: v1
kind: Service
metadata:
  name: canopy-server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: canopy-server
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
