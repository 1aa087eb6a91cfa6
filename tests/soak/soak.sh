#!/usr/bin/env bash
# soak.sh: a bounded soak of canopy-server. N canopy-load clients stream for M minutes while the
# server process is sampled every S seconds (RSS, high-water mark, fds, threads, /metrics
# counters, /healthz). Fails on memory or fd growth, a frame-rate collapse, protocol errors,
# client errors, an unhealthy /healthz or an unclean shutdown. See tests/soak/README.md.
set -uo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.." || exit 2
repo=$(pwd)

usage() {
  cat <<'EOF'
usage: tests/soak/soak.sh [options]

Runs canopy-server on 127.0.0.1 (a free port) and canopy-load against it for a bounded time,
samples the server process every interval and checks for growth and errors.
  --clients N       concurrent canopy-load clients (default 4)
  --minutes M       soak length in minutes, fractional allowed (default 3)
  --width W         frame width (default 320)
  --height H        frame height (default 240)
  --fps F           target frames per second per client, 1..60 (default 30)
  --interval S      sample period in seconds (default 5)
  --render-threads N  the server's render threads, 1..8 (default 1)
  --out DIR         output folder (default: a new mktemp folder, printed)
  --server BIN      canopy-server binary (default build/bin/canopy-server)
  --load BIN        canopy-load binary (default build/bin/canopy-load)
  --help            this text
Writes DIR/samples.csv, DIR/summary.json, DIR/load.json, DIR/server.log, DIR/load.log and,
with gnuplot, DIR/soak.png. Exit codes: 0 every check passed, 1 a check failed, 2 bad usage.
EOF
}

die_usage() { echo "soak.sh: $*" >&2; exit 2; }
is_uint() { [[ "$1" =~ ^[0-9]+$ ]]; }
is_num() { [[ "$1" =~ ^[0-9]+([.][0-9]+)?$|^[.][0-9]+$ ]]; }
positive() { awk -v v="$1" 'BEGIN { exit !(v + 0 > 0) }'; }

clients=4 minutes=3 width=320 height=240 fps=30 interval=5 out="" render_threads=1
server_bin=$repo/build/bin/canopy-server
load_bin=$repo/build/bin/canopy-load

while [ $# -gt 0 ]; do
  opt=$1
  case "$opt" in
    --help|-h) usage; exit 0 ;;
    --clients|--minutes|--width|--height|--fps|--interval|--render-threads|--out|--server|--load)
      [ $# -ge 2 ] || die_usage "missing value for $opt (try --help)"
      val=$2; shift 2 ;;
    --*=*) set -- "${opt%%=*}" "${opt#*=}" "${@:2}"; continue ;;
    *) die_usage "unknown option '$opt' (try --help)" ;;
  esac
  case "$opt" in
    --clients) { is_uint "$val" && [ "$val" -ge 1 ] && [ "$val" -le 1000 ]; } ||
                 die_usage "--clients must be an integer in [1, 1000], got '$val'"
               clients=$((10#$val)) ;;
    --minutes) { is_num "$val" && positive "$val"; } || die_usage "--minutes must be a positive number, got '$val'"
               minutes=$val ;;
    --width) { is_uint "$val" && [ "$val" -ge 16 ] && [ "$val" -le 1920 ]; } ||
               die_usage "--width must be an integer in [16, 1920], got '$val'"
             width=$((10#$val)) ;;
    --height) { is_uint "$val" && [ "$val" -ge 16 ] && [ "$val" -le 1200 ]; } ||
                die_usage "--height must be an integer in [16, 1200], got '$val'"
              height=$((10#$val)) ;;
    --fps) { is_num "$val" && awk -v v="$val" 'BEGIN { exit !(v >= 1 && v <= 60) }'; } ||
             die_usage "--fps must be a number in [1, 60] (the server's default range), got '$val'"
           fps=$val ;;
    --interval) { is_num "$val" && awk -v v="$val" 'BEGIN { exit !(v >= 0.5) }'; } ||
                  die_usage "--interval must be a number of seconds >= 0.5, got '$val'"
                interval=$val ;;
    --render-threads) { is_uint "$val" && [ "$val" -ge 1 ] && [ "$val" -le 8 ]; } ||
                        die_usage "--render-threads must be an integer in [1, 8], got '$val'"
                      render_threads=$((10#$val)) ;;
    --out) [ -n "$val" ] || die_usage "--out must not be empty"; out=$val ;;
    --server) server_bin=$val ;;
    --load) load_bin=$val ;;
  esac
done

[ -x "$server_bin" ] || die_usage "canopy-server not found or not executable: $server_bin (./canopy build)"
[ -x "$load_bin" ] || die_usage "canopy-load not found or not executable: $load_bin (./canopy build)"
for tool in curl python3; do
  command -v "$tool" >/dev/null || die_usage "$tool not found (deploy/install-deps.sh installs it)"
done

duration=$(awk -v m="$minutes" 'BEGIN { d = m * 60; printf (d == int(d) ? "%d" : "%.3f"), d }')
awk -v d="$duration" -v i="$interval" 'BEGIN { exit !(d >= 2 * i) }' ||
  die_usage "--minutes $minutes is shorter than two sample intervals ($interval s)"
capacity=$((clients + 2))

if [ -z "$out" ]; then
  out=$(mktemp -d /tmp/canopy-soak.XXXXXX) || { echo "soak.sh: mktemp failed" >&2; exit 1; }
else
  mkdir -p "$out" || { echo "soak.sh: cannot create $out" >&2; exit 1; }
  rm -f "$out"/samples.csv "$out"/summary.json "$out"/load.json "$out"/soak.png \
        "$out"/server.log "$out"/server.err "$out"/load.log
fi
out=$(cd "$out" && pwd)
echo "soak: $clients clients, ${minutes} min (${duration} s), ${width}x${height} @ ${fps} fps, sample every ${interval} s"
echo "soak: output in $out"

now() { date +%s.%N; }
server_pid="" load_pid="" server_rc="" server_stopped=0

stop_server() {  # SIGTERM, up to 30 s, then SIGKILL; sets server_rc
  [ -n "$server_pid" ] && [ "$server_stopped" -eq 0 ] || return 0
  server_stopped=1
  kill -TERM "$server_pid" 2>/dev/null
  local _
  for _ in $(seq 1 300); do
    kill -0 "$server_pid" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "$server_pid" 2>/dev/null; then
    echo "soak: canopy-server did not exit 30 s after SIGTERM; killing it" >&2
    kill -KILL "$server_pid" 2>/dev/null
  fi
  wait "$server_pid" 2>/dev/null
  server_rc=$?
}
cleanup() {
  if [ -n "$load_pid" ] && kill -0 "$load_pid" 2>/dev/null; then
    kill -TERM "$load_pid" 2>/dev/null; sleep 1; kill -KILL "$load_pid" 2>/dev/null
    wait "$load_pid" 2>/dev/null
  fi
  stop_server
}
trap cleanup EXIT
trap 'echo "soak: interrupted" >&2; exit 130' INT TERM

fail_early() {  # a run that cannot go on: record it and stop
  echo "FAIL - $*"
  python3 - "$out/summary.json" "$*" <<'PY'
import json, sys
json.dump({"ok": False, "error": sys.argv[2], "checks": [{"name": "setup", "ok": False, "detail": sys.argv[2]}]},
          open(sys.argv[1], "w"), indent=2)
PY
  echo "soak: FAILED (summary: $out/summary.json)"
  exit 1
}

# --- server --------------------------------------------------------------------------------------
"$server_bin" --port 0 --host 127.0.0.1 --max-sessions "$capacity" --render-threads "$render_threads" \
  >"$out/server.log" 2>"$out/server.err" &
server_pid=$!
port="" t_start=$(now)
while :; do
  port=$(sed -n 's|.*serving http://127\.0\.0\.1:\([0-9][0-9]*\)/.*|\1|p' "$out/server.log" | head -1)
  [ -n "$port" ] && break
  if ! kill -0 "$server_pid" 2>/dev/null; then
    wait "$server_pid" 2>/dev/null; rc=$?
    server_stopped=1
    tail -n 20 "$out/server.err" >&2
    fail_early "canopy-server exited during start (rc $rc; log $out/server.err)"
  fi
  if awk -v a="$t_start" -v b="$(now)" 'BEGIN { exit !(b - a > 120) }'; then
    tail -n 20 "$out/server.err" >&2
    fail_early "canopy-server did not print 'serving http://127.0.0.1:PORT/' within 120 s"
  fi
  sleep 0.2
done
base=http://127.0.0.1:$port
echo "soak: canopy-server pid $server_pid on port $port (max-sessions $capacity, render-threads $render_threads)"

metrics() { curl -s --max-time 3 "$base/metrics" 2>/dev/null; }
metric() {  # metric TEXT NAME -> value or empty
  awk -v n="$2" '$1 == n && !done { print $2; done = 1 }' <<<"$1"
}
proc_field() {  # proc_field NAME -> the number in /proc/PID/status
  awk -v n="$1:" '$1 == n { print $2; exit }' "/proc/$server_pid/status" 2>/dev/null
}

m0=$(metrics)
frames0=$(metric "$m0" canopy_frames_sent_total)
frames0=${frames0:-0}
rss_idle=$(proc_field VmRSS)

# --- load ----------------------------------------------------------------------------------------
"$load_bin" --url "ws://127.0.0.1:$port/ws" --clients "$clients" --duration "$duration" --fps "$fps" \
  --width "$width" --height "$height" --verify --report "$out/load.json" --quiet >"$out/load.log" 2>&1 &
load_pid=$!
t0=$(now)

# --- samples -------------------------------------------------------------------------------------
csv=$out/samples.csv
echo "t_s,rss_kb,hwm_kb,fds,threads,sessions,frames_sent,fps,dropped,protocol_errors,healthz,heap_bytes" >"$csv"
prev_t=0 prev_frames=$frames0 k=0
# The last sample is taken at least 1.5 s before the clients' end, so that they are all still in.
last_t=$(awk -v d="$duration" 'BEGIN { printf "%.3f", d - 1.5 }')
while :; do
  k=$((k + 1))
  target=$(awk -v k="$k" -v i="$interval" 'BEGIN { printf "%.3f", k * i }')
  awk -v t="$target" -v l="$last_t" 'BEGIN { exit !(t <= l) }' || break
  wait_s=$(awk -v t0="$t0" -v t="$target" -v n="$(now)" 'BEGIN { w = t0 + t - n; printf "%.3f", (w > 0 ? w : 0) }')
  sleep "$wait_s"
  kill -0 "$load_pid" 2>/dev/null || { echo "soak: canopy-load ended early (t=${target} s)"; break; }
  kill -0 "$server_pid" 2>/dev/null || { echo "soak: canopy-server is gone (t=${target} s)"; break; }
  t=$(awk -v t0="$t0" -v n="$(now)" 'BEGIN { printf "%.1f", n - t0 }')
  rss=$(proc_field VmRSS) hwm=$(proc_field VmHWM) threads=$(proc_field Threads)
  anon=$(proc_field RssAnon) file=$(proc_field RssFile)
  fds=$(find "/proc/$server_pid/fd" -mindepth 1 -maxdepth 1 2>/dev/null | wc -l)
  m=$(metrics)
  sessions=$(metric "$m" canopy_sessions)
  frames=$(metric "$m" canopy_frames_sent_total)
  dropped=$(metric "$m" canopy_frames_dropped_total)
  perr=$(metric "$m" canopy_protocol_errors_total)
  cache=$(metric "$m" canopy_impostor_cache_bytes)
  heap=$(metric "$m" canopy_heap_in_use_bytes)
  [ -n "$cache" ] && { [ -n "${cache_first:-}" ] || cache_first=$cache; cache_last=$cache; }
  tex=$(metric "$m" canopy_impostor_texture_bytes)
  budget=$(metric "$m" canopy_impostor_budget_bytes)
  [ -n "$tex" ] && [ "${tex%.*}" -gt "${tex_max:-0}" ] && tex_max=${tex%.*}
  [ -n "$budget" ] && tex_budget=${budget%.*}
  healthz=$(curl -s -o /dev/null --max-time 3 -w '%{http_code}' "$base/healthz" 2>/dev/null)
  rate=$(awk -v f="${frames:-0}" -v pf="$prev_frames" -v t="$t" -v pt="$prev_t" \
           'BEGIN { printf "%.2f", (t > pt ? (f - pf) / (t - pt) : 0) }')
  [ -n "$frames" ] && prev_frames=$frames
  prev_t=$t
  echo "$t,${rss:-},${hwm:-},$fds,${threads:-},${sessions:-},${frames:-},$rate,${dropped:-},${perr:-},${healthz:-000},${heap:-}" >>"$csv"
  mb() { awk -v c="${1:-}" 'BEGIN { if (c == "") print "?"; else printf "%.1f", c / 1048576 }'; }
  printf 'soak: t=%6ss rss=%7s kB (anon %s, file %s) hwm=%7s kB heap=%s MB fds=%4s threads=%3s sessions=%2s fps=%7s sent=%8s dropped=%6s perr=%s healthz=%s cache=%s MB textures=%s MB\n' \
    "$t" "${rss:-?}" "${anon:-?}" "${file:-?}" "${hwm:-?}" "$(mb "${heap:-}")" "$fds" "${threads:-?}" "${sessions:-?}" "$rate" "${frames:-?}" \
    "${dropped:-?}" "${perr:-?}" "${healthz:-000}" "$(mb "${cache:-}")" "$(mb "${tex:-}")"
done

# --- end of the load run -------------------------------------------------------------------------
load_rc=""
deadline=$(awk -v n="$(now)" -v d="$duration" 'BEGIN { printf "%.3f", n + d + 60 }')
while kill -0 "$load_pid" 2>/dev/null; do
  if awk -v n="$(now)" -v d="$deadline" 'BEGIN { exit !(n > d) }'; then
    echo "soak: canopy-load still running 60 s after its duration; killing it" >&2
    kill -KILL "$load_pid" 2>/dev/null
    break
  fi
  sleep 0.5
done
wait "$load_pid" 2>/dev/null
load_rc=$?
load_pid=""
m_end=$(metrics)
perr_end=$(metric "$m_end" canopy_protocol_errors_total)
frames_end=$(metric "$m_end" canopy_frames_sent_total)
stop_server
echo "soak: canopy-load exited $load_rc; canopy-server exited $server_rc after SIGTERM"

# --- plot (optional) -----------------------------------------------------------------------------
if command -v gnuplot >/dev/null && [ "$(wc -l <"$csv")" -gt 1 ]; then
  gnuplot <<EOF 2>"$out/gnuplot.log" || echo "soak: gnuplot failed (see $out/gnuplot.log)"
set terminal png size 1000,560
set output '$out/soak.png'
set datafile separator ','
set key outside bottom center horizontal noenhanced
set grid
set title 'canopy soak: $clients clients, ${width}x${height} @ ${fps} fps per client' noenhanced
set xlabel 'time since load start (s)'
set ylabel 'server RSS (MB)'
set y2label 'aggregate frames sent per second'
set ytics nomirror
set y2tics
set yrange [0:*]
set y2range [0:*]
plot '$csv' every ::1 using 1:(\$2/1024) with linespoints lw 2 title 'RSS (MB)' axes x1y1, \
     '' every ::1 using 1:(\$3/1024) with lines dt 2 title 'HWM (MB)' axes x1y1, \
     '' every ::1 using 1:8 with linespoints lw 2 title 'fps (all clients)' axes x1y2
EOF
  [ -s "$out/gnuplot.log" ] || rm -f "$out/gnuplot.log"
fi

# --- verdicts ------------------------------------------------------------------------------------
python3 - "$out" "$clients" "$capacity" "$duration" "$load_rc" "$server_rc" "${perr_end:-}" \
  "${frames_end:-}" "$minutes" "$width" "$height" "$fps" "$interval" "${rss_idle:-}" "${cache_first:-}" "${cache_last:-}" \
  "${tex_max:-}" "${tex_budget:-}" <<'PY'
import csv, json, os, statistics, sys

(out, clients, capacity, duration, load_rc, server_rc, perr_end, frames_end,
 minutes, width, height, fps, interval, rss_idle, cache_first, cache_last, tex_max,
 tex_budget) = sys.argv[1:19]
clients, capacity, duration = int(clients), int(capacity), float(duration)
load_rc = int(load_rc) if load_rc else -1
server_rc = int(server_rc) if server_rc else -1

def num(v):
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return int(x) if x.is_integer() and "." not in str(v) else x

rows = []
with open(os.path.join(out, "samples.csv")) as f:
    for r in csv.DictReader(f):
        rows.append({k: (v if k == "healthz" else num(v)) for k, v in r.items()})

checks = []
def check(name, ok, detail):
    checks.append({"name": name, "ok": bool(ok), "detail": detail})

# canopy-load: exit code, report errors, frames for every client.
report = None
try:
    report = json.load(open(os.path.join(out, "load.json")))
except (OSError, ValueError) as e:
    report_error = str(e)
check("canopy-load exited 0", load_rc == 0, f"rc {load_rc}")
load_fig = {}
if report is None:
    check("canopy-load report readable", False, f"load.json: {report_error}")
else:
    step = report["steps"][-1] if report.get("steps") else {}
    cs = step.get("per_client", [])
    tot = step.get("totals", {})
    errs = {c["id"]: c.get("errors") for c in cs if c.get("error_count", 0)}
    check("canopy-load report: no errors",
          report.get("ok") is True and tot.get("errors", 1) == 0 and not errs,
          f"ok={report.get('ok')}, errors={tot.get('errors')}" + (f", per client {errs}" if errs else ""))
    frames = [c.get("frames", 0) for c in cs]
    check("every client received frames",
          len(cs) == clients and frames and min(frames) > 0 and tot.get("clients_with_frames") == clients,
          f"{len(cs)} of {clients} clients in the report, frames min {min(frames) if frames else 0}, "
          f"total {tot.get('frames')}, {tot.get('fps')} fps, verified {sum(c.get('verified', 0) for c in cs)}")
    load_fig = {"frames": tot.get("frames"), "fps": tot.get("fps"), "errors": tot.get("errors"),
                "reconnects": tot.get("reconnects"), "clients_with_frames": tot.get("clients_with_frames"),
                "latency_ms": tot.get("latency_ms"), "min_client_frames": min(frames) if frames else 0}

# Server: protocol errors, /healthz, shutdown.
perrs = [r["protocol_errors"] for r in rows if r["protocol_errors"] is not None]
pe = num(perr_end) if perr_end else (perrs[-1] if perrs else None)
check("no protocol errors on the server", pe == 0 and all(p == 0 for p in perrs),
      f"canopy_protocol_errors_total {pe if pe is not None else 'unreadable'} at the end")
below = [r for r in rows if r["sessions"] is not None and r["sessions"] < capacity]
bad_h = [(r["t_s"], r["healthz"]) for r in below if r["healthz"] != "200"]
unread = [r["t_s"] for r in rows if r["sessions"] is None]
check("/healthz 200 in every sample below capacity", rows and not bad_h and not unread,
      f"{len(below)} samples below capacity {capacity}" + (f", not 200: {bad_h}" if bad_h else "")
      + (f", /metrics unreadable at t={unread}" if unread else ""))
check("canopy-server exited 0 after SIGTERM", server_rc == 0, f"rc {server_rc}")
tmax, tbud = num(tex_max), num(tex_budget)
check("impostor texture memory within impostors.cache_mb",
      tmax is not None and tbud is not None and 0 < tmax <= tbud,
      f"max {tmax / 1048576:.1f} MB of {tbud / 1048576:.1f} MB" if tmax and tbud else
      f"canopy_impostor_texture_bytes {tex_max!r}, budget {tex_budget!r}")

# Warm-up: the first 20 % of the run or the first 2 samples, whichever skips more.
skip_t = [i for i, r in enumerate(rows) if r["t_s"] < 0.2 * duration]
skip = max(2, len(skip_t))
post = rows[skip:]
fig = {"rss_kb_idle_before_load": num(rss_idle), "samples": len(rows), "warmup_samples": skip, "post_warmup_samples": len(post)}
if len(post) < 3:
    check("enough samples after warm-up (>= 3)", False,
          f"{len(post)} samples after skipping {skip}; run longer or sample more often")
else:
    third = max(1, len(post) // 3)
    first, last = post[:third], post[-third:]
    med = lambda rs, k: statistics.median(r[k] for r in rs if r[k] is not None)
    rss_a, rss_b = med(first, "rss_kb"), med(last, "rss_kb")
    growth = rss_b - rss_a
    # 16 MB floor: allocator arenas (llvmpipe, glibc) occasionally step up once by ~10 MB and
    # stay flat; a leak keeps climbing and passes any floor on a longer run.
    limit = max(16384.0, 0.05 * rss_a)
    # The heap in use (canopy_heap_in_use_bytes) is the leak's own measure: RSS also holds what
    # the allocator keeps of freed blocks (the server keeps up to 256 MB: M_TRIM_THRESHOLD),
    # per thread arena of 64 MB, so RSS may step up once by as much as an arena the first time
    # a thread's peak lands in one after the warm-up (seen once: +36 MB at t = 50 s, flat after).
    # A sample may land mid-frame, with llvmpipe's per-frame blocks in use (134-202 MB in one
    # run): a third's least is its floor, which a leak raises. The floor also steps by 25-36 MB
    # once in a while and stays there, up or down (seen in fresh-clone runs: 99.7 -> 125 MB at
    # t = 30-35 s, 173 -> 137 MB at t = 100 s; per run it sits anywhere from 99 to 173 MB). A
    # leak raises every third's floor; a step only one. So growth past the limit from the first
    # third to the last fails only if it goes on from the middle third to the last as well, by
    # more than half the limit: for a steady leak that is the same condition, for a step
    # between the first two thirds it is not.
    middle = post[third:-third] or post[third:third + 1]
    heap_ok = None
    if all(r.get("heap_bytes") is not None for r in first + middle + last):
        heap_a = min(r["heap_bytes"] for r in first)
        heap_m = min(r["heap_bytes"] for r in middle)
        heap_b = min(r["heap_bytes"] for r in last)
        heap_limit = max(8 << 20, 0.05 * heap_a)
        heap_ok = heap_b - heap_a <= heap_limit or heap_b - heap_m <= heap_limit / 2
        check("heap in use grows within max(8 MB, 5 %)", heap_ok,
              f"least {heap_a / 1048576:.1f} MB (first third) -> {heap_m / 1048576:.1f} MB (middle) "
              f"-> {heap_b / 1048576:.1f} MB (last third): {(heap_b - heap_a) / 1048576:+.1f} MB "
              f"and {(heap_b - heap_m) / 1048576:+.1f} MB from the middle, limit "
              f"{heap_limit / 1048576:.1f} MB (half from the middle)")
        fig.update({"heap_bytes_least_first_third": heap_a, "heap_bytes_least_middle_third": heap_m,
                    "heap_bytes_least_last_third": heap_b, "heap_growth_limit_bytes": heap_limit})
    arena_kb = 65536.0
    rss_ok = growth <= limit or (heap_ok is True and growth <= limit + arena_kb)
    check("RSS growth within max(16 MB, 5 %) (one 64 MB arena more with the heap in use flat)",
          rss_ok, f"median {rss_a / 1024:.1f} MB (first third) -> {rss_b / 1024:.1f} MB (last "
          f"third): {growth / 1024:+.1f} MB, limit {limit / 1024:.1f} MB" +
          (f" (+{arena_kb / 1024:.0f} MB allowed: heap in use flat)" if heap_ok and growth > limit
           else ""))
    fd_a, fd_b = post[0]["fds"], rows[-1]["fds"]
    check("fd count grows by at most 4", fd_b - fd_a <= 4,
          f"{fd_a:.0f} after warm-up -> {fd_b:.0f} at the end ({fd_b - fd_a:+.0f})")
    fps_a, fps_b = med(first, "fps"), med(last, "fps")
    check("frame rate holds (last third >= 50 % of first)", fps_a > 0 and fps_b >= 0.5 * fps_a,
          f"median {fps_a:.1f} fps (first third) -> {fps_b:.1f} fps (last third)")
    zero = [r["t_s"] for r in post if not (r["fps"] or 0) > 0]
    check("frames sent in every post-warm-up sample", not zero,
          f"min {min(r['fps'] for r in post):.1f} fps" + (f", none at t={zero}" if zero else ""))
    fig.update({
        "rss_kb_first_sample": rows[0]["rss_kb"], "rss_kb_last_sample": rows[-1]["rss_kb"],
        "rss_kb_median_first_third": rss_a, "rss_kb_median_last_third": rss_b,
        "rss_growth_kb": growth, "rss_growth_limit_kb": limit,
        "hwm_kb_last": rows[-1]["hwm_kb"],
        "fds_post_warmup": fd_a, "fds_last": fd_b,
        "threads_last": rows[-1]["threads"],
        "fps_median_first_third": fps_a, "fps_median_last_third": fps_b,
        "fps_min_post_warmup": min(r["fps"] for r in post),
        "frames_dropped_last": rows[-1]["dropped"],
        # Informational (not a check): the impostor cache is bounded by its budget (cache_mb).
        "impostor_cache_bytes_first_sample": num(cache_first),
        "impostor_cache_bytes_last_sample": num(cache_last),
        "impostor_texture_bytes_max": tmax, "impostor_budget_bytes": tbud,
    })

ok = all(c["ok"] for c in checks)
summary = {
    "ok": ok,
    "config": {"clients": clients, "minutes": float(minutes), "duration_s": duration, "width": int(width),
               "height": int(height), "fps": float(fps), "interval_s": float(interval),
               "max_sessions": capacity},
    "exit": {"canopy_load": load_rc, "canopy_server": server_rc},
    "server": fig, "server_frames_sent_total": num(frames_end), "load": load_fig,
    "checks": checks,
}
with open(os.path.join(out, "summary.json"), "w") as f:
    json.dump(summary, f, indent=2)
    f.write("\n")

print()
for c in checks:
    print(f"{'ok  ' if c['ok'] else 'FAIL'} - {c['name']:<50} {c['detail']}")
passed = sum(c["ok"] for c in checks)
print(f"soak: {passed} passed, {len(checks) - passed} failed")
sys.exit(0 if ok else 1)
PY
verdict=$?
echo "soak: $([ "$verdict" -eq 0 ] && echo PASS || echo FAIL); samples $out/samples.csv, summary $out/summary.json"
[ "$verdict" -eq 0 ]
