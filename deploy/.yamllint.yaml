# yamllint rules for deploy/ (compose, Kubernetes manifests, Prometheus Adapter values).
extends: default
rules:
  line-length:
    max: 120
  document-start: disable      # compose and kustomize files do not use "---"
  truthy:
    allowed-values: ["true", "false"]
    check-keys: false
  comments:
    min-spaces-from-content: 1
  indentation:
    spaces: 2
    indent-sequences: consistent
