#!/usr/bin/env bash
# deploy-loopback: two canopy-server replicas behind nginx (deploy/nginx/canopy.conf) on
# 127.0.0.1, 8 canopy-load clients, one replica stopped mid-run (tests/deploy/loopback-lb.sh):
# once with SIGTERM (graceful: 1001, exit 0), once with SIGKILL (a crash). Uses the release
# build (build/bin, built by ./canopy test before the suites); about 1.5 minutes.
set -uo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."
passed=0 failed=0
for sig in TERM KILL; do
  echo "== loopback-lb.sh, backend b stopped with SIG$sig"
  out=$(STOP_SIGNAL=$sig bash tests/deploy/loopback-lb.sh 2>&1)
  rc=$?
  echo "$out"
  line=$(grep -E '^deploy-loopback: [0-9]+ passed, [0-9]+ failed$' <<<"$out" | tail -1)
  p=$(sed -E 's/.* ([0-9]+) passed.*/\1/' <<<"${line:-x 0 passed}")
  f=$(sed -E 's/.* ([0-9]+) failed.*/\1/' <<<"${line:-x 0 failed}")
  [ "$rc" -ne 0 ] && [ "$f" -eq 0 ] && f=1   # died before its summary
  passed=$((passed + p)); failed=$((failed + f))
done
echo "deploy-loopback: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
