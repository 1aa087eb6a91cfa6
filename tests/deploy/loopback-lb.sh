#!/usr/bin/env bash
# loopback-lb.sh: two canopy-server replicas behind Debian's nginx running the shipped
# deploy/nginx/canopy.conf (rendered by deploy/nginx/render.sh), all on 127.0.0.1; canopy-load
# drives 8 clients through nginx, 4 per replica; one replica is stopped mid-run. Like browsers,
# which get the route cookie with GET / and send it with /ws, each group of 4 sends a route
# cookie, one that nginx hashes to its replica: random routes would put all 8 clients on one
# replica in about 1 run of 128.
#
#   tests/deploy/loopback-lb.sh            (binaries from build/bin; CANOPY_BIN=DIR to change)
#
# Checks: nginx serves / (with the route cookie), /healthz, hides /metrics; a route cookie
# sticks to one backend and fresh clients spread over both; both backends hold sessions
# (their own /metrics); a full backend's /healthz says 503; after SIGTERM to backend B (exit 0, sessions closed with 1001) its
# clients reconnect through nginx to A; every client got frames, with no client more than
# GAP_MAX seconds without frames; canopy-load reports no errors. STOP_SIGNAL=KILL stops B
# with SIGKILL instead (a crash: close code 1006 instead of 1001).
# Backends have different max_sessions (A 8, B 9) so /healthz's "capacity" tells which answered.
# Loopback only, bounded in time (about 1 minute); every process it starts is stopped (trap).
# Logs and the canopy-load report: tests/artifacts/deploy-loopback/.
set -euo pipefail
repo=$(cd "$(dirname "$(readlink -f "$0")")/../.." && pwd)
cd "$repo"

bin=${CANOPY_BIN:-$repo/build/bin}
scene=$repo/tests/deploy/tiny-forest.json
clients=8
duration=24        # canopy-load run, seconds
kill_at=9          # seconds into the run when backend B gets SIGTERM
fps=${FPS:-5}       # per client: 8 x 5 fps of 320x240 on one llvmpipe backend after the stop
gap_max=${GAP_MAX:-5}
stop_signal=${STOP_SIGNAL:-TERM}   # TERM: graceful (1001, exit 0); KILL: a crash (1006)
art=$repo/tests/artifacts/deploy-loopback
mkdir -p "$art"
rm -f "$art"/*.log "$art"/report*.json

passed=0 failed=0
ok() { passed=$((passed + 1)); echo "ok   - $*"; }
bad() { failed=$((failed + 1)); echo "FAIL - $*"; }
check() { local what=$1; shift; if "$@"; then ok "$what"; else bad "$what"; fi; }
finish() {
  echo "deploy-loopback: $passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}
die() { bad "$*"; finish || true; exit 1; }

for tool in nginx curl python3; do
  command -v "$tool" >/dev/null || die "$tool not found (deploy/install-deps.sh installs it)"
done
for exe in canopy-server canopy-load; do
  [ -x "$bin/$exe" ] || die "$bin/$exe not built (./canopy build)"
done

tmp=$(mktemp -d /tmp/canopy-lb.XXXXXX)
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for _ in $(seq 1 50); do
    local alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" -eq 0 ] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  cp "$tmp"/*.log "$tmp"/nginx.conf "$tmp"/canopy.conf "$art"/ 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
metric() {  # metric PORT NAME -> value (integer part) or empty
  { curl -fsS --max-time 3 "http://127.0.0.1:$1/metrics" 2>/dev/null || true; } |
    awk -v n="$2" '$1 == n && !done { printf "%d\n", $2; done = 1 }'
}
json_field() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }

# --- two backends (the kernel picks their ports; they print them) ------------------------------
start_backend() {  # start_backend NAME MAX_SESSIONS -> sets port_NAME, pid_NAME
  local name=$1 max=$2 log=$tmp/server-$1.log
  "$bin/canopy-server" --scene "$scene" --host 127.0.0.1 --port 0 --max-sessions "$max" \
    --width 320 --height 240 --target-fps "$fps" >"$log" 2>&1 &
  pids+=($!)
  printf -v "pid_$name" '%s' "$!"
}
wait_backend() {  # wait_backend NAME
  local name=$1 log=$tmp/server-$1.log pid port=""
  pid=$(eval echo "\$pid_$name")
  for _ in $(seq 1 1200); do  # 120 s: GL context + scene on a busy 2-core machine
    port=$(sed -n 's|.*serving http://127\.0\.0\.1:\([0-9]*\)/.*|\1|p' "$log" | head -1)
    [ -n "$port" ] && curl -fsS --max-time 2 "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break
    kill -0 "$pid" 2>/dev/null || { cat "$log"; die "backend $name exited during start"; }
    port=""
    sleep 0.1
  done
  [ -n "$port" ] || { cat "$log"; die "backend $name never answered /healthz"; }
  printf -v "port_$name" '%s' "$port"
}
start_backend a 8
start_backend b 9
wait_backend a
wait_backend b
ok "two canopy-server backends ready (a :$port_a, b :$port_b)"

# --- nginx with the shipped template -----------------------------------------------------------
lb_port=$(free_port)
deploy/nginx/render.sh "127.0.0.1:$lb_port" "127.0.0.1:$port_a" "127.0.0.1:$port_b" >"$tmp/canopy.conf"
mkdir -p "$tmp/nginx-temp"
chmod 0755 "$tmp"
chmod 1777 "$tmp/nginx-temp"
cat >"$tmp/nginx.conf" <<EOF
# loopback-lb.sh: a minimal main config around the rendered deploy/nginx/canopy.conf.
worker_processes 1;
pid $tmp/nginx.pid;
error_log $tmp/nginx-error.log info;
events { worker_connections 256; }
http {
    access_log $tmp/nginx-access.log;
    client_body_temp_path $tmp/nginx-temp/body;
    proxy_temp_path $tmp/nginx-temp/proxy;
    fastcgi_temp_path $tmp/nginx-temp/fastcgi;
    uwsgi_temp_path $tmp/nginx-temp/uwsgi;
    scgi_temp_path $tmp/nginx-temp/scgi;
    include $tmp/canopy.conf;
}
EOF
nginx -t -q -p "$tmp" -e "$tmp/nginx-error.log" -c "$tmp/nginx.conf" || die "nginx -t rejected the rendered config"
nginx -p "$tmp" -e "$tmp/nginx-error.log" -c "$tmp/nginx.conf" -g 'daemon off;' >"$tmp/nginx.log" 2>&1 &
pids+=($!)
nginx_pid=$!
lb=http://127.0.0.1:$lb_port
for _ in $(seq 1 100); do
  curl -fsS --max-time 2 "$lb/lb-healthz" >/dev/null 2>&1 && break
  kill -0 "$nginx_pid" 2>/dev/null || { cat "$tmp/nginx-error.log"; die "nginx exited"; }
  sleep 0.1
done
check "nginx up on :$lb_port with deploy/nginx/canopy.conf" curl -fsS --max-time 2 "$lb/lb-healthz" -o /dev/null

headers=$(curl -sS --max-time 5 -D - -o /dev/null "$lb/")
check "GET / through nginx: 200" grep -q '^HTTP/1.1 200' <<<"$headers"
check "GET / sets the route cookie" grep -qi '^set-cookie: canopy_route=[0-9a-f]\{32\};' <<<"$headers"
check "GET /healthz through nginx: ready" grep -q '"ready":true' <<<"$(curl -fsS --max-time 5 "$lb/healthz")"
check "GET /metrics is not exposed through nginx (404)" \
  test "$(curl -sS --max-time 5 -o /dev/null -w '%{http_code}' "$lb/metrics")" = 404

# Stickiness: one cookie -> always the same backend; fresh clients -> both backends.
caps_of() {  # caps_of [COOKIE] N -> the distinct capacities (8 = a, 9 = b) that answered
  local cookie=$1 n=$2 args=()
  [ -n "$cookie" ] && args=(-H "Cookie: canopy_route=$cookie")
  for _ in $(seq 1 "$n"); do
    json_field "$(curl -fsS --max-time 5 "${args[@]}" "$lb/healthz")" capacity
  done | sort -u | tr '\n' ' '
}
sticky=1
for c in 0123456789abcdef0123456789abcdef feedfacefeedfacefeedfacefeedface 42 canopy; do
  [ "$(caps_of "$c" 6 | wc -w)" -eq 1 ] || sticky=0
done
check "a route cookie sticks to one backend (4 cookies x 6 requests)" test "$sticky" -eq 1
check "cookie-less requests spread over both backends" test "$(caps_of "" 24 | wc -w)" -eq 2

# --- 8 clients through nginx, 4 routed to each backend; backend B stopped mid-run ----------------
route_to() {  # route_to CAPACITY -> a route cookie value that nginx sends to that backend
  local c i
  for i in $(seq 1 64); do
    c=route$i
    [ "$(caps_of "$c" 1)" = "$1 " ] && { echo "$c"; return 0; }
  done
  return 1
}
declare -A route load_pid seed=([a]=1 [b]=101)
route[a]=$(route_to 8) || die "no route cookie of 64 tried reaches backend a"
route[b]=$(route_to 9) || die "no route cookie of 64 tried reaches backend b"
echo "     route cookies: a=${route[a]} b=${route[b]}"
total_a0=$(metric "$port_a" canopy_sessions_total)
for g in a b; do
  "$bin/canopy-load" --url "ws://127.0.0.1:$lb_port/ws" --clients $((clients / 2)) \
    --duration "$duration" --width 320 --height 240 --fps "$fps" --path orbit --reconnect \
    --quiet --cookie "canopy_route=${route[$g]}" --seed "${seed[$g]}" \
    --report "$tmp/report-$g.json" >"$tmp/load-$g.log" 2>&1 &
  load_pid[$g]=$!
  pids+=($!)
done

# Wait until all clients are in (up to kill_at seconds), then look at both backends.
sa=0 sb=0
for _ in $(seq 1 $((kill_at * 10))); do
  sa=$(metric "$port_a" canopy_sessions); sb=$(metric "$port_b" canopy_sessions)
  [ $((${sa:-0} + ${sb:-0})) -ge "$clients" ] && break
  sleep 0.1
done
echo "     sessions before the stop: a=$sa b=$sb"
check "all $clients clients connected through nginx (a=$sa + b=$sb)" test $((${sa:-0} + ${sb:-0})) -eq "$clients"
check "a's route cookie took its clients to backend a (canopy_sessions=$sa)" test "${sa:-0}" -eq $((clients / 2))
check "b's route cookie took its clients to backend b (canopy_sessions=$sb)" test "${sb:-0}" -eq $((clients / 2))
sleep 2
frames_a=$(metric "$port_a" canopy_frames_sent_total)
frames_b=$(metric "$port_b" canopy_frames_sent_total)
check "both backends sent frames (a $frames_a, b $frames_b)" test "${frames_a:-0}" -gt 0 -a "${frames_b:-0}" -gt 0
moved=$sb

kill -"$stop_signal" "$pid_b"
b_rc=0
timeout 15 tail --pid="$pid_b" -f /dev/null || true
wait "$pid_b" 2>/dev/null || b_rc=$?
if [ "$stop_signal" = TERM ]; then
  check "backend b exited 0 after SIGTERM (rc=$b_rc)" test "$b_rc" -eq 0
else
  echo "     backend b killed with SIG$stop_signal (rc=$b_rc)"
fi

# Its clients reconnect through nginx to a.
sa=0
for _ in $(seq 1 80); do
  sa=$(metric "$port_a" canopy_sessions)
  [ "${sa:-0}" -ge "$clients" ] && break
  sleep 0.1
done
check "after the stop all $clients clients are on backend a (canopy_sessions=$sa)" test "${sa:-0}" -eq "$clients"
# A is now full (8 of max_sessions 8): its readiness signal (Kubernetes readinessProbe) says so.
code_full=$(curl -sS --max-time 3 -o "$tmp/healthz-full.json" -w '%{http_code}' "http://127.0.0.1:$port_a/healthz" || true)
check "a full backend answers /healthz 503 with status full (readiness)" \
  bash -c "[ '$code_full' = 503 ] && grep -q '\"status\":\"full\"' '$tmp/healthz-full.json'"
total_a1=$(metric "$port_a" canopy_sessions_total)
check "backend a accepted the $moved moved sessions (sessions_total $total_a0 -> $total_a1)" \
  test $((total_a1 - total_a0)) -ge $((clients))

for g in a b; do
  if ! timeout $((duration + 40)) tail --pid="${load_pid[$g]}" -f /dev/null; then
    die "canopy-load of group $g did not finish in time"
  fi
done
for g in a b; do
  load_rc=0
  wait "${load_pid[$g]}" || load_rc=$?
  check "canopy-load of group $g exited 0 (rc=$load_rc; log: $art/load-$g.log)" test "$load_rc" -eq 0
done
code_free=""
for _ in $(seq 1 30); do
  code_free=$(curl -sS --max-time 3 -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port_a/healthz" || true)
  [ "$code_free" = 200 ] && break
  sleep 0.1
done
check "after the run backend a is ready again (/healthz $code_free)" test "$code_free" = 200
cp "$tmp"/report-?.json "$art"/ 2>/dev/null || true

# --- the report: frames, reconnects, gaps -----------------------------------------------------------
verdicts=$(python3 - "$tmp" "$clients" "$moved" "$gap_max" "$stop_signal" <<'PY'
import json, sys
tmp, clients, moved, gap_max = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
code = 1001 if sys.argv[5] == "TERM" else 1006
cs, dur = [], 0.0
for g in "ab":  # one report per group; ids become a0..a3, b0..b3
    step = json.load(open(f"{tmp}/report-{g}.json"))["steps"][0]
    for c in step["per_client"] if "per_client" in step else step["clients"]:
        cs.append(dict(c, id=f"{g}{c['id']}", group=g))
    dur = max(dur, float(step["duration_s"]))
total = sum(c["frames"] for c in cs)
def line(ok, what): print(("ok " if ok else "FAIL ") + what)
line(len(cs) == clients, f"reports have {len(cs)} clients (want {clients})")
no_frames = [c["id"] for c in cs if c["frames"] <= 0]
line(not no_frames, f"every client got frames (none: {no_frames or '-'}; "
     f"min {min(c['frames'] for c in cs)}, total {total})")
errs = {c["id"]: c["errors"] for c in cs if c["errors"]}
line(not errs, f"no client errors ({errs or 'none'})")
recon = [c for c in cs if c["reconnects"] > 0]
line(len(recon) == moved and all(c["group"] == "b" for c in recon),
     f"{len(recon)} clients reconnected ({[c['id'] for c in recon] or '-'}; "
     f"want the {moved} of group b)")
line(all(code in c.get("close_codes", []) for c in recon),
     f"each reconnected client saw close code {code} from the stopped backend")
gap_key = next((k for k in ("max_gap_s", "longest_gap_s", "max_frame_gap_s") if k in cs[0]), None)
if gap_key:
    worst = max(float(c[gap_key]) for c in cs)
    line(worst <= gap_max, f"longest time without frames {worst:.2f} s <= {gap_max} s ({gap_key})")
else:
    # Fallback while the report has no per-client gap: time without an open socket.
    worst = max(dur - float(c["connected_s"]) for c in cs)
    line(worst <= gap_max, f"longest time disconnected {worst:.2f} s <= {gap_max} s "
         f"(duration - connected_s; the report has no per-client frame gap)")
    slow = [c["id"] for c in cs if c["frames"] < 0.5 * total / clients]
    line(not slow, f"no client far behind the others in frames (below half the mean: {slow or '-'})")
PY
) || verdicts="FAIL could not read $tmp/report-a.json and report-b.json"
while IFS= read -r v; do
  case "$v" in
    "ok "*) ok "${v#ok }" ;;
    *) bad "${v#FAIL }" ;;
  esac
done <<<"$verdicts"

finish
