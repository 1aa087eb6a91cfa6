#!/usr/bin/env bash
# ctest-asan: run the asan preset's tests (every unit, GL and integration test under
# address+undefined sanitizers, with leak checks), as ./canopy test's "all tests (asan+ubsan)".
# The options are in env.sh (with why the leak scan needs intercept_tls_get_addr=0).
set -uo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."
CANOPY_ROOT=$PWD
. tests/sanitizers/env.sh
exec ctest --preset asan -j2 --timeout 900 "$@"
