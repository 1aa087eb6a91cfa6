#!/usr/bin/env bash
# Soak suite: tests/soak/soak.sh with the CI defaults (4 clients at 320x240 for 2 minutes against
# one canopy-server on 127.0.0.1). Fails on RSS or fd growth, a frame-rate collapse, protocol or
# client errors, an unhealthy /healthz or a server that does not exit 0 on SIGTERM.
#   CANOPY_SOAK_MINUTES   soak length in minutes, fractional allowed (default 2)
#   CANOPY_SOAK_CLIENTS   concurrent canopy-load clients (default 4)
# Uses the release build (build/bin, built by ./canopy test before the suites). The samples
# (samples.csv), summary.json, the canopy-load report, logs and soak.png go to build/soak/ci/,
# replaced on each run. Longer soaks: tests/soak/README.md.
set -uo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.." || exit 1

minutes=${CANOPY_SOAK_MINUTES:-2}
clients=${CANOPY_SOAK_CLIENTS:-4}
[[ "$minutes" =~ ^[0-9]+([.][0-9]+)?$|^[.][0-9]+$ ]] ||
  { echo "FAIL - soak: CANOPY_SOAK_MINUTES must be a positive number, got '$minutes'"; exit 2; }
{ [[ "$clients" =~ ^[0-9]+$ ]] && [ "$clients" -ge 1 ]; } ||
  { echo "FAIL - soak: CANOPY_SOAK_CLIENTS must be a positive integer, got '$clients'"; exit 2; }
for exe in canopy-server canopy-load; do
  [ -x "build/bin/$exe" ] || { echo "FAIL - soak: build/bin/$exe not built (./canopy build)"; exit 1; }
done

out=build/soak/ci
mkdir -p "$out"
echo "== soak: $clients clients, $minutes min (output: $out)"
rc=0
bash tests/soak/soak.sh --clients "$clients" --minutes "$minutes" --out "$out" || rc=$?
if [ "$rc" -eq 0 ]; then
  echo "ok   - soak ($clients clients, $minutes min): no growth, no errors"
else
  echo "FAIL - soak ($clients clients, $minutes min): rc $rc; see $out/summary.json and $out/samples.csv"
fi
exit "$rc"
