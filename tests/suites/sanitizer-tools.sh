#!/usr/bin/env bash
# sanitizer-tools: the asan suite's rerun rule (tests/sanitizers/ctest-asan.sh) decides from
# ctest's LastTest.log which failures were only LeakSanitizer's tracer crash; this checks that
# classifier against a log a real ctest run writes (a second or two; needs cmake, python3).
set -euo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."
exec python3 tests/sanitizers/test_lsan_tracer_crashes.py -v
