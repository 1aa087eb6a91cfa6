#!/usr/bin/env bash
# deploy-static: offline checks of deploy/ (no Docker engine, no cluster needed).
#   - yamllint (Debian) on compose files, Kubernetes manifests, adapter values;
#   - kustomize build of both overlays (kubectl kustomize), then schema validation of every
#     object with the npm package kubernetes-models (tests/deploy/validate-k8s.mjs). kubectl
#     create --dry-run=client is NOT used: it needs an API server for discovery, even offline;
#   - content checks of the rendered manifests (probes, GPU limit, HPA metric, ...);
#   - the Dockerfiles linted with npm dockerfilelint; the build stage calls
#     deploy/install-deps.sh and ./canopy's CMake preset; COPY sources exist;
#   - deploy/nginx/render.sh output accepted by `nginx -t`; compose wiring.
# npm packages: tests/deploy/package.json + package-lock.json, installed with `npm ci` into
# tests/deploy/node_modules (git-ignored) when missing or stale.
set -uo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."

passed=0 failed=0
ok() { passed=$((passed + 1)); echo "ok   - $*"; }
bad() { failed=$((failed + 1)); echo "FAIL - $*"; }
check() { local what=$1; shift; if "$@"; then ok "$what"; else bad "$what"; fi; }
has() { grep -Eq -- "$1" "$2"; }
tmp=$(mktemp -d /tmp/canopy-deploy-static.XXXXXX)
trap 'rm -rf "$tmp"' EXIT

for tool in yamllint kubectl node npm nginx; do
  command -v "$tool" >/dev/null || bad "$tool not found (deploy/install-deps.sh installs it)"
done

# --- npm linters ---------------------------------------------------------------------------------
lintdir=tests/deploy
if [ ! -f "$lintdir/node_modules/.package-lock.json" ] ||
   [ "$lintdir/package-lock.json" -nt "$lintdir/node_modules/.package-lock.json" ]; then
  (cd "$lintdir" && npm ci --no-audit --no-fund --loglevel=error) >"$tmp/npm.log" 2>&1 ||
    { cat "$tmp/npm.log"; bad "npm ci in $lintdir"; }
fi

# --- YAML ----------------------------------------------------------------------------------------
yaml_files=(deploy/compose.yaml deploy/compose.gpu.yaml deploy/k8s)
check "yamllint: compose + k8s ($(find deploy/compose*.yaml deploy/k8s -name '*.yaml' | wc -l) files)" \
  yamllint -s -c deploy/.yamllint.yaml "${yaml_files[@]}"

# --- Kubernetes ----------------------------------------------------------------------------------
for o in cpu gpu; do
  out=$tmp/k8s-$o.yaml
  if kubectl kustomize "deploy/k8s/overlays/$o" >"$out" 2>"$tmp/kustomize-$o.err"; then
    ok "kubectl kustomize deploy/k8s/overlays/$o ($(grep -c '^kind:' "$out") objects)"
  else
    cat "$tmp/kustomize-$o.err"; bad "kubectl kustomize deploy/k8s/overlays/$o"; continue
  fi
  if node "$lintdir/validate-k8s.mjs" "$out" >"$tmp/validate-$o.log" 2>&1; then
    ok "schema validation of overlay $o (kubernetes-models: $(grep -c '^ok' "$tmp/validate-$o.log") objects)"
  else
    cat "$tmp/validate-$o.log"; bad "schema validation of overlay $o"
  fi
  check "yamllint of the rendered overlay $o" yamllint -s -d '{extends: relaxed, rules: {line-length: disable}}' "$out"
  for kind in ConfigMap Deployment Service Ingress HorizontalPodAutoscaler PodDisruptionBudget; do
    has "^kind: $kind\$" "$out" || bad "overlay $o has no $kind"
  done
  check "overlay $o: readiness on /healthz, liveness + startup on /metrics" \
    python3 - "$out" <<'PY'
import sys, yaml
docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
dep = next(d for d in docs if d["kind"] == "Deployment")
pod = dep["spec"]["template"]["spec"]
c = pod["containers"][0]
assert c["readinessProbe"]["httpGet"]["path"] == "/healthz"
assert c["livenessProbe"]["httpGet"]["path"] == "/metrics"
assert c["startupProbe"]["httpGet"]["path"] == "/metrics"
# Graceful stop: grace covers preStop + the server's 3 s shutdown.
pre = int(c["lifecycle"]["preStop"]["exec"]["command"][-1])
assert pod["terminationGracePeriodSeconds"] >= pre + 5, (pre, pod["terminationGracePeriodSeconds"])
assert pod["securityContext"]["runAsNonRoot"] is True
assert c["resources"]["requests"]["cpu"] and c["resources"]["limits"]["memory"]
assert "--config" in c["args"]
# The ConfigMap the pod mounts is the generated one.
cm = next(d for d in docs if d["kind"] == "ConfigMap")
assert any(v.get("configMap", {}).get("name") == cm["metadata"]["name"] for v in pod["volumes"])
hpa = next(d for d in docs if d["kind"] == "HorizontalPodAutoscaler")
m = hpa["spec"]["metrics"][0]
assert m["type"] == "Pods" and m["pods"]["metric"]["name"] == "canopy_sessions"
import json
max_sessions = json.loads(cm["data"]["server.json"])["max_sessions"]
q = str(m["pods"]["target"]["averageValue"])
target = float(q[:-1]) / 1000 if q.endswith("m") else float(q)
assert 0 < target < max_sessions, (target, max_sessions)
ing = next(d for d in docs if d["kind"] == "Ingress")
a = ing["metadata"]["annotations"]
assert a["nginx.ingress.kubernetes.io/affinity"] == "cookie"
assert int(a["nginx.ingress.kubernetes.io/proxy-read-timeout"]) >= 3600
PY
done
check "gpu overlay: nvidia.com/gpu limit, GPU node selector + toleration, EGL device" python3 - "$tmp/k8s-gpu.yaml" <<'PY'
import json, sys, yaml
docs = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
pod = next(d for d in docs if d["kind"] == "Deployment")["spec"]["template"]["spec"]
c = pod["containers"][0]
assert int(c["resources"]["limits"]["nvidia.com/gpu"]) >= 1
assert pod["nodeSelector"]["nvidia.com/gpu.present"] == "true"
assert any(t["key"] == "nvidia.com/gpu" for t in pod["tolerations"])
cm = next(d for d in docs if d["kind"] == "ConfigMap")
assert json.loads(cm["data"]["server.json"])["gl"] == "device"
PY
check "cpu overlay: no GPU resources" bash -c "! grep -q 'nvidia.com/gpu' '$tmp/k8s-cpu.yaml'"
check "the Prometheus Adapter rule serves canopy_sessions" \
  has 'seriesQuery: .canopy_sessions\{' deploy/k8s/prometheus-adapter/values.yaml

# --- Dockerfiles -----------------------------------------------------------------------------------
for df in deploy/Dockerfile deploy/nginx/Dockerfile; do
  if (cd "$lintdir" && npx --no-install dockerfilelint "../../$df") >"$tmp/dfl.log" 2>&1; then
    ok "dockerfilelint $df"
  else
    cat "$tmp/dfl.log"; bad "dockerfilelint $df"
  fi
done
d=deploy/Dockerfile
check "Dockerfile: build stage FROM debian:bookworm" has '^FROM debian:bookworm AS build' $d
check "Dockerfile: build stage runs deploy/install-deps.sh" has '^RUN deploy/install-deps.sh( |$)' $d
check "Dockerfile: runtime stage runs install-deps.sh --runtime" has 'install-deps.sh --runtime' $d
# ./canopy's build is `cmake --preset "$preset"` + `cmake --build --preset "$preset"`, release by default.
check "./canopy builds with the release preset" \
  bash -c "grep -q 'preset=\${1:-release}' canopy && grep -q 'cmake --preset \"\$preset\"' canopy && grep -q 'cmake --build --preset \"\$preset\"' canopy"
check "Dockerfile: cmake --preset release" has 'cmake --preset release( |$)' $d
check "Dockerfile: cmake --build --preset release" has 'cmake --build --preset release( |$)' $d
check "Dockerfile: non-root USER" has '^USER [1-9][0-9]*' $d
check "Dockerfile: EXPOSE 8080" has '^EXPOSE 8080$' $d
check "Dockerfile: HEALTHCHECK on /healthz" has '/healthz' <(sed -n '/^HEALTHCHECK/,/^[A-Z]/p' $d)
check "Dockerfile: NVIDIA EGL vendor file" has '/usr/share/glvnd/egl_vendor.d/10_nvidia.json' $d
check "Dockerfile: NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility" \
  has 'NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility' $d
check "Dockerfile: curl (HEALTHCHECK) is in install-deps.sh's runtime list" \
  bash -c "deploy/install-deps.sh --help >/dev/null && sed -n '/^runtime=(/,/^)/p' deploy/install-deps.sh | grep -qw curl"
missing=""
while read -r src; do
  [ -e "$src" ] || missing="$missing $src"
  # .dockerignore must not drop it either
  grep -qx "${src%/}" .dockerignore && missing="$missing $src(ignored)"
done < <(awk '/^COPY / && !/--from=/ { for (i = 2; i < NF; i++) print $i }' $d)
check "Dockerfile: every COPY source exists and is in the build context${missing:+ (missing:$missing)}" test -z "$missing"
check ".dockerignore keeps build dirs, node_modules and tests/artifacts out" \
  bash -c "grep -qx build .dockerignore && grep -qx 'build-\*' .dockerignore && grep -q node_modules .dockerignore && grep -qx tests/artifacts .dockerignore"

# --- nginx template + compose -----------------------------------------------------------------------
mkdir -p "$tmp/ngx/t"
deploy/nginx/render.sh 127.0.0.1:9 127.0.0.1:1 127.0.0.1:2 127.0.0.1:3 >"$tmp/ngx/canopy.conf"
cat >"$tmp/ngx/nginx.conf" <<EOF
pid $tmp/ngx/nginx.pid;
events {}
http {
  client_body_temp_path $tmp/ngx/t; proxy_temp_path $tmp/ngx/t; fastcgi_temp_path $tmp/ngx/t;
  uwsgi_temp_path $tmp/ngx/t; scgi_temp_path $tmp/ngx/t;
  include $tmp/ngx/canopy.conf;
}
EOF
check "nginx -t accepts deploy/nginx/canopy.conf rendered for 3 backends" \
  nginx -t -q -p "$tmp/ngx" -e "$tmp/ngx/error.log" -c "$tmp/ngx/nginx.conf"
check "render.sh writes one upstream server per backend" test "$(grep -c '^ *server 127.0.0.1:[123] ' "$tmp/ngx/canopy.conf")" -eq 3
check "render.sh leaves no placeholder outside comments" \
  bash -c "! grep -v '^[[:space:]]*#' '$tmp/ngx/canopy.conf' | grep -q '@[A-Z_]*@'"
check "render.sh sets the listen address" grep -q '^ *listen 127.0.0.1:9;' "$tmp/ngx/canopy.conf"
check "render.sh rejects a bad backend" bash -c "! deploy/nginx/render.sh 80 'a;b' >/dev/null 2>&1"
t=deploy/nginx/canopy.conf
check "nginx template: WebSocket upgrade headers" \
  bash -c "grep -q 'proxy_set_header Upgrade \$http_upgrade' $t && grep -q 'proxy_set_header Connection \$canopy_connection_upgrade' $t"
check "nginx template: long read timeout on /ws" has 'proxy_read_timeout 3600s' $t
check "nginx template: sticky hash on the route cookie" has 'hash \$canopy_route consistent' $t
check "compose: lb renders the same template (deploy/nginx)" \
  bash -c "grep -q 'COPY canopy.conf render.sh' deploy/nginx/Dockerfile && grep -q 'render.sh >' deploy/nginx/Dockerfile"
check "compose: replicas, healthcheck, lb waits for healthy backends, GPU reservation" python3 - <<'PY'
import yaml
c = yaml.safe_load(open("deploy/compose.yaml"))
g = yaml.safe_load(open("deploy/compose.gpu.yaml"))
s = c["services"]
canopy, lb = s["canopy"], s["lb"]
assert "replicas" in canopy["deploy"]
assert canopy["build"]["dockerfile"] == "deploy/Dockerfile" and canopy["build"]["context"] == ".."
assert "/healthz" in " ".join(canopy["healthcheck"]["test"])
assert canopy["stop_signal"] == "SIGTERM"
assert lb["depends_on"]["canopy"]["condition"] == "service_healthy"
assert lb["environment"]["CANOPY_BACKENDS"].startswith("canopy:")
dev = g["services"]["canopy"]["deploy"]["resources"]["reservations"]["devices"][0]
assert dev["driver"] == "nvidia" and "gpu" in dev["capabilities"]
assert "device" in g["services"]["canopy"]["command"]
PY
check "the deploy test scripts parse (bash -n / sh -n)" \
  bash -c "for f in tests/deploy/*.sh tests/suites/deploy-*.sh; do bash -n \"\$f\" || exit 1; done && sh -n deploy/nginx/render.sh"

echo "deploy-static: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
