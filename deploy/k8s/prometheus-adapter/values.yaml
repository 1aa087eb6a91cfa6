# Prometheus Adapter (Helm chart prometheus-community/prometheus-adapter) values: serves the
# custom metric "canopy_sessions" (open sessions per pod, the gauge from canopy-server's
# /metrics) to the HorizontalPodAutoscaler in deploy/k8s/base/hpa.yaml.
#   helm install prometheus-adapter prometheus-community/prometheus-adapter \
#     -n monitoring -f deploy/k8s/prometheus-adapter/values.yaml
#   kubectl get --raw "/apis/custom.metrics.k8s.io/v1beta1/namespaces/NS/pods/*/canopy_sessions"
# Prometheus must scrape the pods (they carry prometheus.io/scrape annotations) and label each
# series with `namespace` and `pod` (the usual kubernetes_sd relabeling does).
prometheus:
  url: http://prometheus-server.monitoring.svc
  port: 80
rules:
  default: false
  custom:
    - seriesQuery: 'canopy_sessions{namespace!="",pod!=""}'
      resources:
        overrides:
          namespace: {resource: namespace}
          pod: {resource: pod}
      name:
        matches: ^canopy_sessions$
        as: canopy_sessions
      metricsQuery: max(<<.Series>>{<<.LabelMatchers>>}) by (<<.GroupBy>>)
    # Optional: the share of capacity in use (sessions / max_sessions), if you prefer a target
    # that does not change with max_sessions (e.g. averageValue: 750m).
    - seriesQuery: 'canopy_sessions_capacity{namespace!="",pod!=""}'
      resources:
        overrides:
          namespace: {resource: namespace}
          pod: {resource: pod}
      name:
        matches: ^canopy_sessions_capacity$
        as: canopy_session_utilization
      metricsQuery: >-
        max(canopy_sessions{<<.LabelMatchers>>}) by (<<.GroupBy>>)
        / max(<<.Series>>{<<.LabelMatchers>>}) by (<<.GroupBy>>)
