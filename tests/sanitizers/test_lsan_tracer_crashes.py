#!/usr/bin/env python3
"""Checks lsan_tracer_crashes.py against a LastTest.log that a real ctest run writes.

A throwaway CMake project holds one test per case (each prints what such a process prints
and exits as it would); ctest runs them with -j2, and the classifier must name exactly the
test whose only fault is LeakSanitizer's tracer crash after gtest's "[  PASSED  ]".
usage: python3 tests/sanitizers/test_lsan_tracer_crashes.py (needs cmake and ctest)
"""

import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import lsan_tracer_crashes  # noqa: E402

TRACER = ("Tracer caught signal 11: addr=0x3820 pc=0x7f81d42e80f0 sp=0x7f81b865dd10\\n"
          "==7685==LeakSanitizer has encountered a fatal error.\\n")
PASSED = "[       OK ] S.t (401 ms)\\n[  PASSED  ] 1 test.\\n"

# name -> (what it prints, exit status, seconds it sleeps before exiting)
CASES = {
    "Case.TracerOnly": (PASSED + TRACER, 1, 0),
    "Case.TracerAfterGtestFailure": ("[  FAILED  ] S.t\\n" + TRACER, 1, 0),
    "Case.TracerAndLeak": (PASSED + "ERROR: LeakSanitizer: detected memory leaks\\n" + TRACER, 1,
                           0),
    "Case.TracerAndUbsan": (PASSED + "x.cpp:3:5: runtime error: signed overflow\\n" + TRACER, 1,
                            0),
    "Case.TracerBeforePassed": (TRACER + PASSED, 1, 0),
    "Case.TimedOutBeforePassed": (TRACER, 0, 5),
    "Case.PlainFailure": ("[  FAILED  ] S.t\\n", 1, 0),
    "Case.Passes": (PASSED + TRACER, 0, 0),
}


class RealCtestLog(unittest.TestCase):
    def test_only_the_tracer_only_failure_is_listed(self):
        with tempfile.TemporaryDirectory() as d:
            lines = ["cmake_minimum_required(VERSION 3.20)", "project(lsan_log NONE)",
                     "enable_testing()"]
            for name, (text, rc, sleep) in CASES.items():
                script = os.path.join(d, name + ".sh")
                with open(script, "w") as f:
                    f.write("printf '%s'\nsleep %d\nexit %d\n" % (text, sleep, rc))
                lines.append("add_test(NAME %s COMMAND sh %s)" % (name, script))
            lines.append("set_tests_properties(Case.TimedOutBeforePassed PROPERTIES TIMEOUT 1)")
            with open(os.path.join(d, "CMakeLists.txt"), "w") as f:
                f.write("\n".join(lines) + "\n")
            build = os.path.join(d, "build")
            subprocess.run(["cmake", "-S", d, "-B", build], check=True, stdout=subprocess.DEVNULL)
            r = subprocess.run(["ctest", "-j2"], cwd=build, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
            self.assertNotEqual(r.returncode, 0, "the failing cases must fail ctest")
            log = os.path.join(build, "Testing", "Temporary", "LastTest.log")
            with open(log, encoding="utf-8") as f:
                text = f.read()
            self.assertEqual(lsan_tracer_crashes.tracer_only_failures(text), ["Case.TracerOnly"])

    def test_an_empty_or_foreign_log_lists_nothing(self):
        self.assertEqual(lsan_tracer_crashes.tracer_only_failures(""), [])
        self.assertEqual(lsan_tracer_crashes.tracer_only_failures(
            "Tracer caught signal 11\nLeakSanitizer has encountered a fatal error\n"), [])


if __name__ == "__main__":
    unittest.main()
