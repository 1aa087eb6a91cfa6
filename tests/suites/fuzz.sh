#!/usr/bin/env bash
# Fuzz suite: builds the `fuzz` preset (clang, libFuzzer + address/undefined sanitizers) and runs
# every libFuzzer target for a bounded time. Fails on any crash, leak, timeout or sanitizer report.
#   CANOPY_FUZZ_SECONDS   seconds per target (default 30)
#   CANOPY_FUZZ_JOBS      targets run at once (default: the number of cores)
#   CANOPY_FUZZ_BUILD     build folder (default build-fuzz, the preset's)
# New corpus entries go to build-fuzz/fuzz-out/<target>/corpus (the committed seeds in
# tests/fuzz/corpus/<target>/ are only read); crash inputs land in build-fuzz/fuzz-out/<target>/.
# Needs clang; the build compiles every unit-test module with clang (warnings are errors).
set -euo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."

seconds=${CANOPY_FUZZ_SECONDS:-30}
[[ "$seconds" =~ ^[0-9]+$ ]] && [ "$seconds" -gt 0 ] || { echo "fuzz.sh: CANOPY_FUZZ_SECONDS must be a positive integer" >&2; exit 2; }

build=${CANOPY_FUZZ_BUILD:-}
if [ -z "$build" ]; then
  cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz
  build=build-fuzz
else
  cmake --preset fuzz -B "$build" >/dev/null
  cmake --build "$build"
fi

# target:max_len (bytes). The protocol parsers see up to one text message (65536) plus a bit;
# scene files are bounded so one input cannot take seconds.
targets=(protocol_client_fuzz:70000 protocol_server_fuzz:70000 frame_header_fuzz:256
         scene_fuzz:4096 treegen_cli_fuzz:512)

out=$build/fuzz-out
mkdir -p "$out"
# Each libFuzzer process is one thread: run as many at once as there are cores (each still
# gets its full time), so the suite takes ceil(targets / cores) rounds instead of one per target.
jobs=${CANOPY_FUZZ_JOBS:-$(nproc)}
[[ "$jobs" =~ ^[0-9]+$ ]] && [ "$jobs" -gt 0 ] || { echo "fuzz.sh: CANOPY_FUZZ_JOBS must be a positive integer" >&2; exit 2; }

run_one() {  # run_one NAME MAX_LEN: one bounded run; its exit status goes to DIR/rc
  local name=$1 max_len=$2 dir=$out/$1 rc=0
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$build/bin/$name" -max_total_time="$seconds" -max_len="$max_len" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$dir/" \
    "$dir/corpus" "tests/fuzz/corpus/$name" >"$dir/fuzz.log" 2>&1 || rc=$?
  echo "$rc" >"$dir/rc"
}

for entry in "${targets[@]}"; do
  name=${entry%%:*}
  max_len=${entry##*:}
  mkdir -p "$out/$name/corpus"
  rm -f "$out/$name/rc"
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
  echo "== fuzz $name (${seconds}s, max_len $max_len)"
  run_one "$name" "$max_len" &
done
wait

summary=()
failed=0
for entry in "${targets[@]}"; do
  name=${entry%%:*}
  dir=$out/$name
  log=$dir/fuzz.log
  rc=$(cat "$dir/rc" 2>/dev/null || echo "?")
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || echo "?")
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || echo "?")
  status=ok
  if [ "$rc" != 0 ]; then
    status="FAILED (rc $rc)"
    failed=1
    echo "== fuzz $name failed; the end of $log:" >&2
    tail -n 40 "$log" >&2
  fi
  summary+=("$(printf '%-22s %12s %8s %8s  %s' "$name" "$execs" "$cov" "$ft" "$status")")
done

echo
printf '%-22s %12s %8s %8s  %s\n' target executions edges features status
printf '%s\n' "${summary[@]}" | tee "$out/summary.txt"
exit "$failed"
