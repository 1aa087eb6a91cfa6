#!/usr/bin/env bash
# sanitizer-tools: the asan suite's leak scan, checked in a GL test process with the suite's own
# options (tests/sanitizers/env.sh, lsan.supp): a leak is reported by name, and the layout on
# which GCC 12's runtime crashes the scan does not (about 15 s; needs build-asan/, cc, python3).
set -euo pipefail
cd "$(dirname "$(readlink -f "$0")")/../.."
exec python3 tests/sanitizers/test_leak_scan.py -v
