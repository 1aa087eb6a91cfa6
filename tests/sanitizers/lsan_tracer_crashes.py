#!/usr/bin/env python3
"""List the tests of a ctest run that failed only because LeakSanitizer itself crashed.

usage: lsan_tracer_crashes.py LASTTEST_LOG

LeakSanitizer runs its leak check at process exit on a "tracer" thread that stops every other
thread and scans their stacks and TLS. Rarely, that tracer takes a SIGSEGV of its own ("Tracer
caught signal 11", then "LeakSanitizer has encountered a fatal error") after the test body has
passed, here in processes that loaded and unloaded Mesa's GL driver. It is a known sanitizer
fault (google/sanitizers#1170, #1554) that no suppression can hide: no leak was found and no
check failed, the leak check just did not finish.

This script reads ctest's Testing/Temporary/LastTest.log and prints, one per line, the name of
every failed test whose output shows that crash and nothing else wrong: gtest's "[  PASSED  ]"
before the crash (a timed-out test never prints it), and no gtest failure, no AddressSanitizer
or UndefinedBehaviorSanitizer report, no leak report. The caller, tests/sanitizers/ctest-asan.sh,
reruns exactly those. Exit 0 (2 on a usage error); a log it cannot read lists nothing, so every
failure then counts.
"""

import re
import sys

TRACER = "Tracer caught signal"
FATAL = "LeakSanitizer has encountered a fatal error"
GTEST_PASSED = "[  PASSED  ]"
# Anything here means the test really failed (or we cannot tell), so it is never rerun.
REAL_FAILURES = (
    "[  FAILED  ]",
    "ERROR: AddressSanitizer",
    "ERROR: LeakSanitizer: detected memory leaks",
    "runtime error:",
)


def tracer_only_failures(text):
    names = []
    # Each test's section starts with "N/M Testing: NAME"; ctest writes a section whole when
    # its test ends, even under -j, and a passed one holds a "Test Passed." line.
    sections = re.split(r"^(?=\d+/\d+ Testing: )", text, flags=re.M)
    for s in sections:
        head = re.match(r"\d+/\d+ Testing: (\S+)", s)
        if not head:
            continue
        if "\nTest Passed." in s:
            continue
        # gtest's "[  PASSED  ]" summary first (the body ran to the end and passed; a timed-out
        # test never prints it), then the tracer's crash in the exit-time leak check.
        passed = s.find(GTEST_PASSED)
        if passed < 0 or s.find(TRACER, passed) < 0 or FATAL not in s:
            continue
        if not any(r in s for r in REAL_FAILURES):
            names.append(head.group(1))
    return names


def main():
    if len(sys.argv) != 2:
        print("usage: lsan_tracer_crashes.py LASTTEST_LOG", file=sys.stderr)
        return 2
    try:
        with open(sys.argv[1], encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError as e:
        print(f"lsan_tracer_crashes: {e}", file=sys.stderr)
        return 0
    for name in tracer_only_failures(text):
        print(name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
