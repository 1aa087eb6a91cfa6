#!/usr/bin/env bash
# ctest-asan: run the asan preset's tests (every unit, GL and integration test under
# address+undefined sanitizers, with leak checks), as ./canopy test's "all tests (asan+ubsan)".
#
# One rerun, of one kind of failure only: a test whose body passed and whose exit-time leak
# check then died of LeakSanitizer's own tracer crash (tests/sanitizers/lsan_tracer_crashes.py
# says exactly what qualifies). Those tests, at most MAX_RERUN of them, run once more and must
# pass; every other failure fails the suite as it stands. Each rerun is printed, so the crash
# stays visible rather than hidden.
set -uo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."
MAX_RERUN=3
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export LSAN_OPTIONS="suppressions=$PWD/tests/sanitizers/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
log=build-asan/Testing/Temporary/LastTest.log
failed_log=build-asan/Testing/Temporary/LastTestsFailed.log
# A run that fails before any test ends must not be judged by an older run's logs.
rm -f "$log" "$failed_log"

ctest --preset asan -j2 --timeout 900 "$@" && exit 0
mapfile -t crashed < <(python3 tests/sanitizers/lsan_tracer_crashes.py "$log")
failed=$(grep -c . "$failed_log" 2>/dev/null); failed=${failed:-0}
if [ "${#crashed[@]}" -eq 0 ] || [ "${#crashed[@]}" -ne "$failed" ] ||
   [ "${#crashed[@]}" -gt "$MAX_RERUN" ]; then
  echo "ctest-asan: ctest failed ($failed tests failed, ${#crashed[@]} of them only by" \
       "LeakSanitizer's tracer crash): no rerun (only when every failure is that crash," \
       "at most $MAX_RERUN)"
  exit 1
fi
# Exact names as one anchored regex; test names hold only [A-Za-z0-9_./] here, dots escaped.
re="^($(printf '%s\n' "${crashed[@]}" | sed 's/\./\\./g' | paste -sd'|'))\$"
echo "ctest-asan: LeakSanitizer's exit-time tracer crashed after these passed (a sanitizer" \
     "fault, not a test result); rerunning them once: ${crashed[*]}"
ctest --preset asan --timeout 900 -R "$re" "$@"
